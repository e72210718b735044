$schema: "https://json-schema.org/draft/2020-12/schema"
title: reuse workflow configuration
description: >
  Configuration of the Snakemake workflow (config/config.yaml). Validated, with defaults filled
  in, by reuse/workflow/config.py when the workflow loads; an error names the file, line and key.
type: object
additionalProperties: false
$defs:
  probability:
    type: number
    minimum: 0
    maximum: 1
  task_name:
    type: string
    pattern: "^[A-Za-z][A-Za-z0-9_]*$"
  pair:
    type: object
    additionalProperties: false
    required: [source, target]
    properties:
      source:
        $ref: "#/$defs/task_name"
        description: Source task A (a key of `tasks`); its explorations give the TRANSFER bins.
      target:
        $ref: "#/$defs/task_name"
        description: Target task B (a key of `tasks`) where REUSE runs.
      runs_dir:
        type: [string, "null"]
        default: null
        description: >
          Folder of recorded REUSE run files for this pair (required when the target's backend is
          hardware; the workflow then never produces them). Files are taken in sorted name order,
          one per repetition.
  simple_pair:
    type: object
    additionalProperties: false
    required: [source, target]
    properties:
      source: {$ref: "#/$defs/task_name", description: Source task (a key of `tasks`).}
      target: {$ref: "#/$defs/task_name", description: Target task (a key of `tasks`).}
  xy:
    type: array
    items: {type: number}
    minItems: 2
    maxItems: 2
  pair_ref:
    type: object
    additionalProperties: false
    required: [source, target]
    properties:
      source: {$ref: "#/$defs/task_name", description: Source task of the pair shown.}
      target: {$ref: "#/$defs/task_name", description: Target task of the pair shown.}
      repetition:
        type: integer
        minimum: 0
        default: 0
        description: Repetition whose run is shown (must be < repetitions).
properties:
  output_dir:
    type: string
    minLength: 1
    default: data
    description: >
      Folder under which every output and log of the workflow goes, so that two config files
      (e.g. config.yaml and hardware-analogue.yaml) keep their results side by side. A folder of
      its own: not /, the checkout or a folder above it, nor inside reuse/, workflow/ or config/;
      no control character or brace.
  interactions:
    type: integer
    minimum: 1
    maximum: 100000
    default: 1000
    description: >
      Interactions per run, the budget n of docs/method.md section 1 (the key was `n` before;
      a config that still uses it is refused with the new name).
  repetitions:
    type: integer
    minimum: 1
    maximum: 1000
    default: 10
    description: Repetitions of every exploration and reuse run (docs/method.md section 6).
  seeds:
    type: object
    additionalProperties: false
    default: {}
    description: Seed offsets; repetition r uses offset + r.
    properties:
      explore:
        type: integer
        minimum: 0
        default: 0
        description: Seed of EXPLORE for repetition r is explore + r.
      reuse:
        type: integer
        minimum: 0
        default: 1000
        description: Seed of REUSE for repetition r is reuse + r.
  tasks:
    type: object
    minProperties: 1
    description: >
      Tasks by name. A task named as in config/tasks.yaml starts from that definition and the keys
      given here override it (physics key by key); any other task gives at least shape, size_mm
      and position_mm. Defaults are reuse.sim.task.Task's, plus the workflow's backend keys.
    propertyNames: {$ref: "#/$defs/task_name"}
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        shape:
          enum: [cube, ball]
          description: Object kind.
        size_mm:
          type: number
          minimum: 1
          maximum: 200
          description: Cube side or ball diameter, mm.
        position_mm:
          $ref: "#/$defs/xy"
          description: Object centre (x, y) on the table, mm, robot base frame.
        mass_kg:
          type: number
          minimum: 0.0001
          maximum: 10
          description: Object mass, kg.
        table_z_mm:
          type: number
          minimum: -1000
          maximum: 1000
          description: Height of the table plane in the robot base frame, mm.
        arena_mm:
          type: number
          minimum: 50
          maximum: 2000
          description: Side of the cubic arena (walls and ceiling), mm; S spans +-arena_mm/2.
        arena_centre_mm:
          $ref: "#/$defs/xy"
          description: Arena centre (x, y), mm.
        marker_diameter_mm:
          type: number
          minimum: 0.5
          maximum: 100
          description: Diameter of the marker sphere, the only body touching the object, mm.
        physics:
          type: object
          additionalProperties: false
          description: Scene physics (our choice, docs/method.md section 4.5).
          properties:
            time_step_s:
              type: number
              minimum: 0.0001
              maximum: 0.05
              description: Physics time step, s (240 Hz).
            lateral_friction:
              type: number
              minimum: 0
              maximum: 10
              description: Lateral friction coefficient.
            rolling_friction:
              type: number
              minimum: 0
              maximum: 1
              description: Rolling friction coefficient.
            spinning_friction:
              type: number
              minimum: 0
              maximum: 1
              description: Spinning friction coefficient.
            restitution:
              type: number
              minimum: 0
              maximum: 1
              description: Restitution coefficient.
            sleep_threshold:
              type: number
              minimum: 0
              maximum: 1
              description: Bullet's own sleeping threshold (speed), m/s.
            solver_iterations:
              type: integer
              minimum: 1
              maximum: 1000
              description: Constraint solver iterations per step.
            rest_speed_mm_s:
              type: number
              minimum: 0
              maximum: 1000
              description: Rest rule, speed below which the object is at rest, mm/s.
            rest_spin_rad_s:
              type: number
              minimum: 0
              maximum: 100
              description: Rest rule, angular speed below which the object is at rest, rad/s.
            rest_time_s:
              type: number
              minimum: 0
              maximum: 10
              description: Rest rule, time at rest (marker out of reach) before the object sleeps, s.
        backend:
          enum: [sim, hardware]
          default: sim
          description: >
            sim: the workflow runs EXPLORE in simulation. hardware: the explorations are recorded
            run files in runs_dir, used as they are and never produced.
        runs_dir:
          type: [string, "null"]
          default: null
          description: >
            Folder of recorded EXPLORE run files (*.parquet, sorted by name, one per repetition);
            required when backend is hardware.
  pairs:
    type: array
    minItems: 1
    items: {$ref: "#/$defs/pair"}
    description: Source -> target pairs; each gets `repetitions` REUSE runs.
  explore:
    type: object
    additionalProperties: false
    default: {}
    description: EXPLORE parameters (docs/method.md section 1), shared by REUSE.
    properties:
      k_boot:
        type: integer
        minimum: 0
        default: 300
        description: Interactions of pure motor (or reuse) babbling before goal babbling may start; <= n.
      p_goal:
        $ref: "#/$defs/probability"
        default: 0.9
        description: Probability of goal babbling once t >= k_boot.
      p_random:
        $ref: "#/$defs/probability"
        default: 0.8
        description: Probability that a goal is uniform in S rather than in a salient grid cell.
  reuse:
    type: object
    additionalProperties: false
    default: {}
    description: REUSE parameters (docs/method.md section 1).
    properties:
      p_transfer:
        $ref: "#/$defs/probability"
        default: 0.5
        description: Probability that a motor-babbling step becomes reuse babbling.
      abandon:
        type: object
        additionalProperties: false
        default: {}
        description: Stop reuse babbling for the rest of a run once the first reused commands proved unproductive (an extension; off keeps the paper's REUSE).
        properties:
          enabled:
            type: boolean
            default: false
            description: Apply the rule.
          window:
            type: integer
            minimum: 1
            default: 30
            description: Reuse steps observed before deciding.
          min_salient_fraction:
            type: number
            minimum: 0
            maximum: 1
            default: 0.1
            description: Reuse stops when fewer than this fraction of the first window reuse steps were salient.
  grid:
    type: object
    additionalProperties: false
    default: {}
    description: Sensory grid shared by goal babbling (dx, dy) and TRANSFER (dx, dy, saliency).
    properties:
      cells:
        type: integer
        minimum: 1
        maximum: 1000
        default: 20
        description: Cells per displacement axis.
      saliency_cells:
        type: integer
        minimum: 1
        maximum: 10
        default: 2
        description: Cells along the saliency axis (TRANSFER).
  learner:
    type: object
    additionalProperties: false
    default: {}
    description: LWLR forward model and L-BFGS-B inverse model of EXPLORE and REUSE (docs/method.md section 5).
    properties:
      lwlr_k:
        type: [integer, "null"]
        minimum: 1
        default: null
        description: LWLR neighbours k; null means 2 d_M + 1 (53).
      inverse_maxiter:
        type: integer
        minimum: 1
        default: 500
        description: L-BFGS-B maxiter (original setup 500).
      inverse_ftol:
        type: number
        exclusiveMinimum: 0
        default: 1.0e-5
        description: L-BFGS-B ftol (original setup 1e-5).
      inverse_gtol:
        type: number
        exclusiveMinimum: 0
        default: 1.0e-3
        description: L-BFGS-B gtol (original setup 1e-3).
      inverse_gradient:
        enum: [analytic, finite-difference]
        default: analytic
        description: Gradient of the LWLR prediction (exact Jacobian, or finite differences as originally).
      inverse_objective:
        enum: [squared, norm]
        default: squared
        description: Minimise the squared distance to the goal, or its norm.
      inverse_maxls:
        type: integer
        minimum: 1
        default: 5
        description: L-BFGS-B line-search evaluations per iteration (the LWLR surface jumps where its neighbour set changes).
      saliency_weight:
        type: number
        exclusiveMinimum: 0
        default: 1000.0
        description: Weight of the saliency residual in the inverse objective; 1000 is the original code's 0/1000 saliency scale, 1 weighs losing contact like 1 mm. Effects, grids and the evaluation keep saliency 0/1.
      kind:
        enum: [lwlr-lbfgsb, nn-mutate]
        default: lwlr-lbfgsb
        description: The learner of goal babbling; lwlr-lbfgsb is the paper's, nn-mutate perturbs the command of the nearest observed effect.
      mutation:
        type: number
        minimum: 0
        maximum: 1
        default: 0.05
        description: nn-mutate only; half-width of the uniform perturbation of each motor dimension, as a fraction of its range.
  evaluation:
    type: object
    additionalProperties: false
    default: {}
    description: Nearest-neighbour evaluation (docs/method.md section 5).
    properties:
      n_goals:
        type: integer
        minimum: 1
        maximum: 100000
        default: 150
        description: Size of the fixed test set E (goals uniform in the (dx, dy) box, saliency 1).
      test_seed:
        type: [integer, "null"]
        minimum: 0
        default: null
        description: Seed of the test goals; null derives it from the task name (same for every run of a task).
      coverage_radius_mm:
        type: number
        exclusiveMinimum: 0
        maximum: 150
        default: 12.5
        description: Disc radius of the coverage measure, mm.
  plots:
    type: object
    additionalProperties: false
    default: {}
    description: Figure style and the runs shown by the single-run figures.
    properties:
      style:
        enum: [white, whitegrid, dark, darkgrid, ticks]
        default: whitegrid
        description: seaborn axes style.
      context:
        enum: [paper, notebook, talk, poster]
        default: paper
        description: seaborn plotting context (scales fonts and lines).
      palette:
        type: string
        default: colorblind
        description: seaborn palette name for the with/without-reuse and strategy colours.
      font_scale:
        type: number
        exclusiveMinimum: 0
        maximum: 5
        default: 1.0
        description: seaborn font scale.
      dpi:
        type: integer
        minimum: 30
        maximum: 1200
        default: 150
        description: Resolution of the PNG files.
      early_window:
        type: array
        items: {type: integer, minimum: 0}
        minItems: 2
        maxItems: 2
        default: [100, 300]
        description: >
          Ticks [t0, t1] averaged for the early-error comparison (claims table and sweep
          figure); t0 <= t1 <= n.
      late_window:
        type: array
        items: {type: integer, minimum: 0}
        minItems: 2
        maxItems: 2
        default: [400, 700]
        description: >
          Ticks [t0, t1] averaged for the late comparison of the claims (Fig. 5 caption: the
          advantage lasts for a cube target and is gone after t = 400 for a ball); t0 <= t1 <= n.
      end_window:
        type: integer
        minimum: 1
        default: 100
        description: >
          The last interactions of a run averaged for the end-of-run comparison of the claims
          (ticks t in [n - end_window, n]); <= n.
      effects_window:
        type: integer
        minimum: 1
        default: 300
        description: >
          The last interactions of a run whose salient effects the skew claim (Fig. 7) compares
          with the source's; <= n.
      fig4:
        $ref: "#/$defs/pair_ref"
        default: {source: ball, target: cube, repetition: 0}
        description: Pair and repetition whose first salient reused command Fig. 4 replays.
      fig6:
        $ref: "#/$defs/simple_pair"
        default: {source: cube, target: cube2}
        description: The dissimilar pair of Fig. 6 (robustness).
      fig7:
        $ref: "#/$defs/pair_ref"
        default: {source: cube, target: ball, repetition: 0}
        description: Fig. 7 shows the source task, the target task and source -> target of one repetition.
  sweep:
    type: object
    additionalProperties: false
    default: {}
    description: >
      Parameter sweep: the full grid p_transfer x k_boot x grid, each point with its own
      explorations, bins, reuse runs and evaluations under Paramspace-style paths.
    properties:
      enabled:
        type: boolean
        default: false
        description: Include the sweep in `all` (the `sweep` target runs it regardless).
      repetitions:
        type: integer
        minimum: 1
        maximum: 1000
        default: 5
        description: Seeds per sweep point.
      pairs:
        type: array
        minItems: 1
        items: {$ref: "#/$defs/simple_pair"}
        default: [{source: cube, target: ball}]
        description: Pairs swept (simulated tasks only; checked when enabled).
      p_transfer:
        type: array
        minItems: 1
        uniqueItems: true
        items: {$ref: "#/$defs/probability"}
        default: [0.25, 0.5, 1.0]
        description: Values of reuse.p_transfer.
      k_boot:
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: integer, minimum: 0}
        default: [100, 300]
        description: Values of explore.k_boot (each <= n).
      grid:
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: integer, minimum: 1, maximum: 1000}
        default: [10, 20, 40]
        description: Values of grid.cells.
  learners:
    type: object
    additionalProperties: false
    default: {}
    description: >
      The learner comparison (`snakemake learners`, not part of `all`): the pairs under each
      learner kind, with and without reuse. Runs under learner.kind are the main experiment's own.
    properties:
      kinds:
        type: array
        minItems: 1
        uniqueItems: true
        items: {enum: [lwlr-lbfgsb, nn-mutate]}
        default: [lwlr-lbfgsb, nn-mutate]
        description: The learner kinds compared (values of learner.kind; the other learner keys are shared).
      repetitions:
        type: integer
        minimum: 1
        maximum: 1000
        default: 10
        description: Repetitions of every run of the comparison (seeds as for the main runs).
      alpha:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.05
        description: Significance of the one-sided test that reuse lowers the early error (plots.early_window).
      pairs:
        type: array
        minItems: 1
        items: {$ref: "#/$defs/simple_pair"}
        default:
          - {source: cube, target: ball}
          - {source: ball, target: cube}
          - {source: cube, target: cube2}
          - {source: cube, target: cube}
          - {source: ball, target: ball}
        description: Pairs compared (simulated tasks of `tasks`).
  abandon:
    type: object
    additionalProperties: false
    default: {}
    description: >
      Abandoning unproductive reuse (`snakemake abandon`, not part of `all`): plain reuse,
      reuse with reuse.abandon on, and no reuse, on similar and dissimilar pairs.
    properties:
      repetitions:
        type: integer
        minimum: 1
        maximum: 1000
        default: 10
        description: Repetitions of every run of the experiment (seeds as for the main runs).
      alpha:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.05
        description: Significance of the one-sided tests between conditions.
      similar:
        type: array
        items: {$ref: "#/$defs/simple_pair"}
        default: [{source: cube, target: ball}]
        description: Pairs where reuse helps; abandoning should keep the benefit (simulated tasks of `tasks`).
      dissimilar:
        type: array
        items: {$ref: "#/$defs/simple_pair"}
        default: [{source: cube, target: cube2}]
        description: Pairs where reused commands rarely touch the target; abandoning should limit the waste.
  publish_with_data:
    type: boolean
    default: false
    description: >
      `snakemake -j2 publish`: put the run's Parquet files themselves in the crate (off: the crate
      records each one's sha256 and size only).
required: [tasks, pairs]
