# Software of every rule: the pinned pip requirements of the repository (environment.txt),
# installed into a Python 3.11 environment. Used with `snakemake --sw-deployment-method conda`;
# the default run uses the interpreter Snakemake itself runs under.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r ../../environment.txt
