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


use rule explore as experiment_explore with:
    output:
        run=X.pattern("explore", "{xtask}"),
    log:
        L.log_of(X.pattern("explore", "{xtask}")),
    params:
        task=lambda w: X.task_json(w.xtask),
        seed=lambda w: X.explore_seed(w.rep),
        learner=lambda w: X.learner_args(w.learner),


use rule transfer_bins as experiment_transfer_bins with:
    input:
        source=lambda w: X.explore(w.exp, w.learner, w.xtask, w.rep),
    output:
        bins=X.pattern("transfer", "{xtask}"),
    log:
        L.log_of(X.pattern("transfer", "{xtask}")),


use rule reuse_babbling as experiment_reuse_babbling with:
    input:
        bins=lambda w: X.transfer(w.exp, w.learner, X.pair[w.xpair].source, w.rep),
    output:
        run=X.pattern("{mode}", "{xpair}"),
    log:
        L.log_of(X.pattern("{mode}", "{xpair}")),
    params:
        task=lambda w: X.task_json(X.pair[w.xpair].target),
        seed=lambda w: X.reuse_seed(w.rep),
        learner=lambda w: X.learner_args(w.learner),
        abandon=lambda w: X.abandon_args(w.mode),


use rule evaluate_explore as experiment_evaluate with:
    input:
        run=lambda w: X.run(w.exp, w.learner, w.stage, w.name, w.rep),
    output:
        evaluation=X.pattern("evaluate", "{stage}", "{name}"),
    log:
        L.log_of(X.pattern("evaluate", "{stage}", "{name}")),
    wildcard_constraints:
        name=_alternation(list(E.sim_tasks) + list(X.pair)),
    params:
        task=lambda w: X.task_json(X.evaluated_task(w.stage, w.name)),
        expect_seed=lambda w: E.expect_seed_args(
            "explore" if w.stage == "explore" else "reuse", None, w.rep
        ),


# `<exp>_results`: the figure of e(t) with and without reuse, the claims table and the results
# fragment of each experiment (scripts/<exp>.py), one rule body for both.
_SUBCATEGORY = {"learners": "Learner comparison", "abandon": "Abandoning reuse"}
for _exp in EXPERIMENTS:
    _out = X.outputs(_exp)
    _shown = dict(category="Experiments", subcategory=_SUBCATEGORY[_exp])

    rule:
        name:
            f"{_exp}_results"
        input:
            **X.inputs(_exp),
        output:
            png=report(_out["figure"]["png"], caption=f"../report/{_exp}.rst", **_shown),
            svg=_out["figure"]["svg"],
            provenance=_out["figure"]["provenance.json"],
            markdown=report(
                _out["table"]["md"], caption=f"../report/{_exp}_claims.rst", **_shown
            ),
            json=_out["table"]["json"],
            table_provenance=_out["table"]["provenance.json"],
            fragment=_out["fragment"],
        log:
            L.log("plots", _exp),
        conda:
            "../envs/reuse.yaml"
        params:
            **X.results_params(_exp),
        script:
            "../scripts/experiment_results.py"
