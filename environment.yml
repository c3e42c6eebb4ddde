# conda env create -f environment.yml && conda activate zpt
# The same environment as `make demo` builds in .venv: torch from conda-forge, the rest by pip.
name: zpt
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pytorch>=2.3  # conda-forge's CPU build; CUDA users: install pytorch with cuda from conda-forge
  - numpy
  - scipy
  - matplotlib
  - pip
  - pip:
      - -e .[dev]
