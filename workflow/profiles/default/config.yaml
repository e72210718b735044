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
# Snakemake re-evaluates the schedule one job-rate timespan after every round that leaves jobs
# waiting, and each timed round schedules the next: the rounds add up with the finished jobs, and
# the last timer holds the process up to one timespan after the last job. The default limit
# (100 jobs per second) re-evaluates every second, statting every input of every ready job each
# time: over a long run that cost more CPU than all the evaluations. Per 5 s, the rounds are five
# times fewer and the hold at exit at most 5 s (a finished job still wakes the scheduler at once;
# 500 jobs per 5 s never limits a 2-core run).
max-jobs-per-timespan: "500/5s"
