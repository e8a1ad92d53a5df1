# Conda environment with the same pins as requirements.lock (pip installs them inside conda).
name: reprolib
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r requirements.lock
      - -e .
