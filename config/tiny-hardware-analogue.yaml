# Tiny overrides of the hardware-analogue config for tests and quick looks:
#   snakemake -j2 all --configfile config/hardware-analogue.yaml config/tiny-hardware-analogue.yaml
# (config/tiny.yaml cannot be stacked on it: its pairs name the 25 mm tasks.)
output_dir: data/tiny-hardware-analogue  # not the full run's folder
interactions: 60
repetitions: 2
explore:
  k_boot: 20
plots:
  dpi: 60
  early_window: [20, 60]
  late_window: [25, 60]
  end_window: 10
  effects_window: 30
sweep:
  repetitions: 1
  k_boot: [10, 20]
  grid: [10]
