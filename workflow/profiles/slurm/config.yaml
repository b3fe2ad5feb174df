# SLURM cluster profile (snakemake-executor-plugin-slurm). Each rule's threads, mem_mb and runtime (minutes) become
# the job's --cpus-per-task, --mem and --time. Set the account/partition for your site, e.g.
#   snakemake --profile workflow/profiles/slurm --configfile workflow/config/paper.yaml \
#             --default-resources slurm_account=ACCOUNT slurm_partition=PARTITION
executor: slurm
# the most threads one job may take (a job's threads = its MPI ranks x engine_threads; the rule's tasks and mpi
# resources make an MPI run one job of `tasks` SLURM tasks, cpus_per_task cores each; docs/mpi.md). No rule is local.
cores: 256
jobs: 200
printshellcmds: true
rerun-incomplete: true
keep-going: true
latency-wait: 60
retries: 1
show-failed-logs: true
default-resources:
  mem_mb: 2000
  runtime: 60
  cpus_per_task: 1
# A DEM run is one engine process on one core: LAMMPS' transport form (pair granular) has no OpenMP variant and
# LIGGGHTS runs one thread (BENCHMARKS.md, "OpenMP"); a config's resources.dem_run.threads raises it where it pays.
