# Local profile: `snakemake --workflow-profile workflow/profiles/default all` (the README's
# command). Two cores, the machine this project is benchmarked on.
cores: 2
# A job killed with Snakemake (SIGKILL, power loss) leaves an "incomplete" marker; rerun it
# instead of stopping. The CLI writes every Parquet file atomically, so a file that exists is
# whole, and Snakemake never hands an incomplete one to the next rule.
rerun-incomplete: true
printshellcmds: false
show-failed-logs: true
# Greedy job selection: with two cores and no other resources there is nothing for the ILP
# scheduler to optimise, and it starts a CBC solver at every scheduling round (about a fifth of
# the full run's CPU went to the scheduler with it).
scheduler: greedy
# Snakemake's default limit (100 jobs per second) also makes the scheduler re-evaluate every
# second, statting every input of every ready job each time: over a long run that cost more CPU
# than all the evaluations. Per 5 s, it re-evaluates every 5 s (a finished job still wakes it at
# once; 500 jobs per 5 s never limits a 2-core run). Its timer would also hold the process up to
# one timespan at exit: the workflow's hooks cancel it (reuse/workflow/timers.py).
max-jobs-per-timespan: "500/5s"
