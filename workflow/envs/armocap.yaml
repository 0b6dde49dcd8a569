# The software every rule runs with, for `snakemake --sdm conda` on machines that use conda
# (for example a cluster). The default install is pip (README, "Set-up"); this file lists the
# same packages as pyproject.toml's dependencies (tests/test_workflow_lint.py keeps them in step).
# After the environment is made, armocap.post-deploy.sh installs the armocap library into it.
channels:
  - conda-forge
  - bioconda
  - nodefaults
dependencies:
  - python >=3.11
  - pip
  - snakemake-minimal >=9,<10  # the script preamble of every job imports snakemake
  - casadi >=3.6
  - numpy >=1.26
  - scipy >=1.11
  - pandas >=2.1
  - matplotlib-base >=3.8
  - seaborn-base >=0.13
  - ezc3d >=1.5
  - pyyaml >=6
  - jsonschema >=4
  - pygments
