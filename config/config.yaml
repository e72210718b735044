# The paper's simulation experiments (docs/method.md sections 1, 5 and 6). Every key is described in
# config/README.md and typed, defaulted and range-checked by workflow/schemas/config.schema.yaml
# when the workflow loads. Change one value and `snakemake -j2 all` reruns only what it touches.

# Every output and log goes under this folder (one per config file, side by side).
output_dir: data
# Interactions per run (the budget n of docs/method.md section 1).
interactions: 1000
# Repetitions of every exploration and every reuse run.
repetitions: 10
# Repetition r explores with seed `seeds.explore + r` and reuses with seed `seeds.reuse + r`.
seeds:
  explore: 0
  reuse: 1000

# Tasks: the object of each scene. A task named as in config/tasks.yaml (cube, ball, cube2,
# cube45, ball45) is that definition; keys given here override it (physics key by key). Any
# other name gives every key of reuse.sim.task.Task without a default (shape, size_mm, position_mm).
# `backend: hardware` + `runs_dir` makes recorded run files the task's explorations.
tasks:
  cube: {}
  ball: {}
  cube2: {}

# Source -> target pairs (docs/method.md section 6). The "without reuse" curve of a target is EXPLORE on it.
pairs:
  - {source: cube, target: ball}
  - {source: ball, target: cube}
  - {source: cube, target: cube2}
  - {source: cube, target: cube}
  - {source: ball, target: ball}

# EXPLORE (docs/method.md section 1, paper values).
explore:
  k_boot: 300
  p_goal: 0.9
  p_random: 0.8

# REUSE: probability that a motor-babbling step becomes reuse babbling.
reuse:
  p_transfer: 0.5
  abandon:                # off: the paper's REUSE. On: stop reuse babbling once it proves unproductive
    enabled: false
    window: 30            # reuse steps observed before deciding
    min_salient_fraction: 0.1  # keep reusing when at least this fraction of them touched the object

# Sensory grid of goal babbling and of TRANSFER.
grid:
  cells: 20
  saliency_cells: 2

# Learner (docs/method.md section 5): LWLR forward model and L-BFGS-B inverse, original setup.
learner:
  lwlr_k: null            # null: 2 d_M + 1 = 53
  inverse_maxiter: 500
  inverse_ftol: 1.0e-5
  inverse_gtol: 1.0e-3
  inverse_gradient: analytic
  inverse_objective: squared
  inverse_maxls: 5        # line-search evaluations per L-BFGS-B iteration
  saliency_weight: 1000.0 # saliency residual weight in the inverse objective (original 0/1000 scale)
  kind: lwlr-lbfgsb       # lwlr-lbfgsb (the paper's) | nn-mutate (the authors' follow-up)
  mutation: 0.05          # nn-mutate: perturbation half-width, fraction of each motor range

# Nearest-neighbour evaluation (docs/method.md section 5).
evaluation:
  n_goals: 150
  test_seed: null         # null: derived from the task name (same goals for every run of a task)
  coverage_radius_mm: 12.5

# Figures: seaborn style, and which runs the single-run figures show.
plots:
  style: whitegrid
  context: paper
  palette: colorblind
  font_scale: 1.0
  dpi: 150
  early_window: [100, 300]
  late_window: [400, 700]   # claims: advantage at the end (cube target) / gone after 400 (ball)
  end_window: 100           # claims: the last 100 interactions
  effects_window: 300       # claims: Fig. 7's skew over the last 300 interactions
  fig4: {source: ball, target: cube, repetition: 0}
  fig6: {source: cube, target: cube2}
  fig7: {source: cube, target: ball, repetition: 0}

# Parameter sweep (paper section VII). Off by default: `snakemake -j2 sweep` runs it anyway.
sweep:
  enabled: false
  repetitions: 5
  pairs:
    - {source: cube, target: ball}
  p_transfer: [0.25, 0.5, 1.0]
  k_boot: [100, 300]
  grid: [10, 20, 40]

# The learner comparison (paper section VII): `snakemake -j2 learners`, not part of `all`. The
# runs under learner.kind are the main experiment's own files; the other kinds' runs go to
# <output_dir>/learners/<kind>/.
learners:
  kinds: [lwlr-lbfgsb, nn-mutate]
  repetitions: 10
  alpha: 0.05             # one-sided test of "reuse lowers the early error" (plots.early_window)
  pairs:
    - {source: cube, target: ball}
    - {source: ball, target: cube}
    - {source: cube, target: cube2}
    - {source: cube, target: cube}
    - {source: ball, target: ball}

# Abandoning unproductive reuse (reuse.abandon; paper sections VI-B.1 and VII): `snakemake -j2
# abandon`, not part of `all`. Plain reuse, abandoning reuse and no reuse on each pair. The
# dissimilar pair: cube2 lies 100 mm (four widths) right of the cube, and of the 603 salient
# commands of one cube exploration (seed 0) one brings the marker within reach of cube2, while
# 14 % of random motor commands reach it: reused commands can only waste interactions there.
abandon:
  repetitions: 10
  alpha: 0.05
  similar:
    - {source: cube, target: ball}
  dissimilar:
    - {source: cube, target: cube2}
