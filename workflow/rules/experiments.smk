# The runs of the `learners` and `abandon` targets (paper section VII) that the main experiment
# does not already make: another learner, abandoning reuse, pairs outside `pairs`. Paths and
# params come from reuse.workflow.experiments; neither target is part of `all`.

from reuse.workflow.experiments import (
    ABANDON_MODE,
    EXPERIMENTS,
    PLAIN_MODE,
    Experiments,
)  # noqa: E402

try:
    X = Experiments(E)
except ReuseError as exc:
    raise SystemExit(f"config error: {exc}") from None


wildcard_constraints:
    exp=_alternation(EXPERIMENTS),
    learner=_alternation(X.kinds + [X.main_kind]),
    mode=_alternation([PLAIN_MODE, ABANDON_MODE]),
    stage=_alternation(["explore", PLAIN_MODE, ABANDON_MODE]),
    xtask=_alternation(E.sim_tasks),
    xpair=_alternation(X.pair),


rule experiment_explore:
    output:
        run=X.pattern("explore", "{xtask}"),
    log:
        L.log_of(X.pattern("explore", "{xtask}")),
    conda:
        "../envs/reuse.yaml"
    params:
        task=lambda w: X.task_json(w.xtask),
        seed=lambda w: X.explore_seed(w.rep),
        n=E.n,
        k_boot=config["explore"]["k_boot"],
        p_goal=config["explore"]["p_goal"],
        p_random=config["explore"]["p_random"],
        grid_cells=config["grid"]["cells"],
        saliency_cells=config["grid"]["saliency_cells"],
        learner=lambda w: X.learner_flags(w.learner),
        stage_hash=E.stage_hash["explore"],
    shell:
        "python -m reuse explore --task {params.task:q} --seed {params.seed} --n {params.n}"
        " --k-boot {params.k_boot} --p-goal {params.p_goal} --p-random {params.p_random}"
        " --grid-cells {params.grid_cells} --saliency-cells {params.saliency_cells}"
        " {params.learner} --out {output.run} > {log} 2>&1"


rule experiment_transfer_bins:
    input:
        source=lambda w: X.explore(w.exp, w.learner, w.xtask, w.rep),
    output:
        bins=X.pattern("transfer", "{xtask}"),
    log:
        L.log_of(X.pattern("transfer", "{xtask}")),
    conda:
        "../envs/reuse.yaml"
    params:
        grid_cells=config["grid"]["cells"],
        saliency_cells=config["grid"]["saliency_cells"],
        stage_hash=E.stage_hash["transfer"],
    shell:
        "python -m reuse transfer --source {input.source} --grid-cells {params.grid_cells}"
        " --saliency-cells {params.saliency_cells} --out {output.bins} > {log} 2>&1"


rule experiment_reuse_babbling:
    input:
        bins=lambda w: X.transfer(w.exp, w.learner, X.pair[w.xpair].source, w.rep),
    output:
        run=X.pattern("{mode}", "{xpair}"),
    log:
        L.log_of(X.pattern("{mode}", "{xpair}")),
    conda:
        "../envs/reuse.yaml"
    params:
        task=lambda w: X.task_json(X.pair[w.xpair].target),
        seed=lambda w: X.reuse_seed(w.rep),
        n=E.n,
        k_boot=config["explore"]["k_boot"],
        p_goal=config["explore"]["p_goal"],
        p_random=config["explore"]["p_random"],
        p_transfer=config["reuse"]["p_transfer"],
        grid_cells=config["grid"]["cells"],
        saliency_cells=config["grid"]["saliency_cells"],
        learner=lambda w: X.learner_flags(w.learner),
        abandon=lambda w: X.abandon_flags(w.mode),
        stage_hash=E.stage_hash["reuse"],
    shell:
        "python -m reuse reuse --task {params.task:q} --bins {input.bins} --seed {params.seed}"
        " --n {params.n} --k-boot {params.k_boot} --p-goal {params.p_goal}"
        " --p-random {params.p_random} --p-transfer {params.p_transfer}"
        " --grid-cells {params.grid_cells} --saliency-cells {params.saliency_cells}"
        " {params.learner} {params.abandon} --out {output.run} > {log} 2>&1"


rule experiment_evaluate:
    input:
        run=lambda w: X.run(w.exp, w.learner, w.stage, w.name, w.rep),
    output:
        evaluation=X.pattern("evaluate", "{stage}", "{name}"),
    log:
        L.log_of(X.pattern("evaluate", "{stage}", "{name}")),
    wildcard_constraints:
        name=_alternation(list(E.sim_tasks) + list(X.pair)),
    conda:
        "../envs/reuse.yaml"
    params:
        task=lambda w: X.task_json(X.evaluated_task(w.stage, w.name)),
        evaluation=E.evaluation,
        stage_hash=E.stage_hash["evaluate"],
    shell:
        "python -m reuse evaluate --task {params.task:q} --run {input.run}"
        " {params.evaluation}"
        " --out {output.evaluation} > {log} 2>&1"
