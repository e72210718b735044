# SLURM profile (snakemake-executor-plugin-slurm):
#   snakemake --workflow-profile workflow/profiles/slurm all
# Adapt slurm_partition / slurm_account (or --slurm-no-account) to your cluster; see
# docs/workflow.md. Short runs are grouped so that many of them become few submissions.
executor: slurm
jobs: 50
rerun-incomplete: true
latency-wait: 60
show-failed-logs: true
# Local rules (all, sweep) stay on the submit host; every other job is submitted.
default-resources:
  slurm_partition: debug
  runtime: 60
  mem_mb: 1500
  cpus_per_task: 1
# One group per stage: the jobs of a stage are independent of each other, so bundling them
# never creates a cycle between group jobs. N components run in one submission.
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
group-components:
  explore: 10
  reuse: 10
  transfer: 20
  evaluate: 20
# squeue as the status command; the cluster keeps finished jobs for MinJobAge >= 120 s.
slurm-status-command: squeue
slurm-init-seconds-before-status-checks: 10
