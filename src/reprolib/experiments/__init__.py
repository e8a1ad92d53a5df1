"""One module per notebook: its parameters (validated) and the computation it calls.

Notebooks stay thin: they validate parameters, call the functions here, plot and write artifacts.
"""
