# Tiny overrides for tests and quick looks: `snakemake -j2 --configfile config/tiny.yaml`.
# Snakemake merges this file over config/config.yaml (mappings key by key, lists replaced).
# Its own output folder, so that a tiny run never overwrites the default config's files.
output_dir: data/tiny
interactions: 60
repetitions: 2
explore:
  k_boot: 20
pairs:
  - {source: cube, target: ball}
  - {source: ball, target: cube}
  - {source: cube, target: cube2}
plots:
  dpi: 60
  early_window: [20, 60]
  late_window: [25, 60]
  end_window: 10
  effects_window: 30
sweep:
  repetitions: 1
  pairs:
    - {source: cube, target: ball}
  p_transfer: [0.5, 1.0]
  k_boot: [10, 20]
  grid: [10]
learners:
  repetitions: 2
  pairs:
    - {source: cube, target: ball}
abandon:
  repetitions: 2
reuse:
  abandon:
    window: 5  # a tiny run holds about ten reuse steps
