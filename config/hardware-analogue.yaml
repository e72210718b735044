# The paper's hardware experiment of Fig. 5 (section VI-A), in simulation: the 45 mm cube and
# ball of the hardware setup (section V-C, config/tasks.yaml's cube45 and ball45), 700
# interactions, every source/target combination of the two, 10 repetitions. Merged over
# config.yaml, with its own output folder:
#   snakemake -j2 all --configfile config/hardware-analogue.yaml
output_dir: data/hardware-analogue
interactions: 700
repetitions: 10
tasks:
  cube45: {}
  ball45: {}
pairs:
  - {source: cube45, target: ball45}
  - {source: ball45, target: cube45}
  - {source: cube45, target: cube45}
  - {source: ball45, target: ball45}
plots:
  fig4: {source: ball45, target: cube45, repetition: 0}
  # Fig. 6's dissimilar pair has no counterpart here (both objects sit at the same place): show
  # the pair where the paper saw reuse turn negative at t = 700; claim C4 says "not in this config".
  fig6: {source: cube45, target: ball45}
  fig7: {source: cube45, target: ball45, repetition: 0}
sweep:
  pairs:
    - {source: cube45, target: ball45}
