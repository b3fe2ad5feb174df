# Workstation profile: local jobs, 2 cores unless --cores says otherwise.
#   snakemake --profile workflow/profiles/default --configfile workflow/config/quick.yaml --cores 2
# A job's threads are capped at --cores; an MPI run (dem_run, threads = ranks) takes the ranks that fit in them, so
# no run starts more processes than cores (docs/mpi.md).
cores: 2
printshellcmds: true
keep-going: false
rerun-incomplete: true
latency-wait: 5
show-failed-logs: true
default-resources:
  mem_mb: 1000
  runtime: 30
resources:
  mem_mb: 16000
