# SLURM profile (snakemake-executor-plugin-slurm, from environment-slurm.txt):
#   pip install -r environment.txt -r environment-slurm.txt
#   snakemake --workflow-profile workflow/profiles/slurm all
# Adapt slurm_partition and slurm_account (add `slurm_account: NAME` below, or pass
# --slurm-no-account) to your cluster; see docs/workflow.md. Short runs are grouped so that
# many of them become few submissions.
executor: slurm
jobs: 50
rerun-incomplete: true
latency-wait: 60
show-failed-logs: true
# Local rules (all, sweep) stay on the submit host; every other job is submitted.
default-resources:
  slurm_partition: debug
  runtime: 15
  mem_mb: 1000
  cpus_per_task: 1
# The pool of one submission (scope local): a group job runs its jobs two at a time on two CPUs
# and asks SLURM for cpus_per_task=2, mem_mb=2000 and the summed runtime of its layers.
resources:
  - cpus_per_task=2
  - mem_mb=2000
set-resource-scopes:
  - cpus_per_task=local
  - mem_mb=local
# One group per stage: the jobs of a run stage are independent of each other, and the plots
# come after everything else, so bundling never creates a cycle between group jobs.
# group-components: how many of a group's jobs share one submission.
groups:
  explore: explore
  reuse_babbling: reuse
  transfer_bins: transfer
  evaluate_explore: evaluate
  evaluate_reuse: evaluate
  sweep_explore: explore
  sweep_reuse_babbling: reuse
  sweep_transfer_bins: transfer
  sweep_evaluate_explore: evaluate
  sweep_evaluate_reuse: evaluate
  fig4_command: plots
  fig4_episode: plots
  fig4: plots
  fig5: plots
  fig6: plots
  fig7: plots
  coverage: plots
  claims: plots
  sweep_summary: plots
group-components:
  explore: 10
  reuse: 10
  transfer: 20
  evaluate: 20
  plots: 10
# squeue as the status command; the cluster keeps finished jobs for MinJobAge >= 120 s.
slurm-status-command: squeue
slurm-init-seconds-before-status-checks: 10
