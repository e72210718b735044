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
