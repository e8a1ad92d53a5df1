"""Environments of the three reports: cartpole (R1), Mariner ship and PyBullet Ackermann car for path
following (R3). Importing :mod:`reprolib.envs.registry` registers them with gymnasium as ``reprolib/...``.

Package ``__init__`` files of reprolib import nothing, so a stage depends only on the modules it uses.
"""
