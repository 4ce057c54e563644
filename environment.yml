# Conda users: `conda env create -f environment.yml && conda activate scara-workbench`.
# The same exact pins as the pip route: everything comes from requirements.lock (one list of versions).
name: scara-workbench
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r requirements.lock
      - -e .
