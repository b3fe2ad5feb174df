# paper: the paper's scale, for a cluster (workflow/profiles/slurm). Base scene `paper` (1e4-1e5 grains,
# Delta_x ~ 1e3 quasi-2D); s from 20 to 2e6, two v_s per s, both drag laws/engines, both closures, and both initial
# conditions for s >= 1e5 (undersaturated state); and the 3D box of Kamath et al. 2022 (Delta_x = 200, Delta_y = 8)
# at s = 2000 and 2e5 on both engines and closures. 364 runs.
name: paper
model:
  n_tau: 32
  tau_max_factor: 12
dem:
  sweep: workflow/config/sweeps/paper.tsv
  scene: paper
  engine_threads: 1  # pair granular has no OpenMP variant: a second thread only adds CPU time (BENCHMARKS.md)
  # MPI ranks of a LAMMPS run by its size: ceil(grains / 1000), at most 16 (docs/mpi.md, the scaling model); a
  # sweep row's `ranks` column overrides it; the LIGGGHTS rows run on one rank
  ranks: {grains_per_rank: 1000, max: 16}
  domains:
    kamath3d: {domain.kind: 3d, domain.Lx: 200.0, domain.Ly: 8.0}
  # contact times and reflective tops by band, from the quick config's measured fastest grains and highest hops
  # (docs/dem.md, "Runs"); the paper's runs are longer and wider, so their extremes are larger: each run's summary
  # reports its head-on overlap and top contact, and the report lists any run over the bounds
  set:
    contact.t_c: 0.03
  overrides:
    - {s_min: 2000, s_max: 2000, tau_min: 0.08, set: {contact.t_c: 0.02}}
    # s = 1e4-1e5: a top out of reach of the long high hops of s = 2e4, below which Q depends on the top
    # (docs/validation.md, "V at s = 200 and 2e4")
    - {s_min: 1.0e+4, set: {wind.top: 4000.0, contact.t_c: 0.015}}
    # s >= 1e5: the quick config's s = 2e5, v_s = 300 runs reach a 6000 d top and ~540 sqrt(g d) in 300 time units;
    # s >= 1e6 scales them to v_s = 1000 (grain speeds as v_s: ~1800 sqrt(g d)). Hop heights grow as v_s^2, to
    # ~2e5 d there: the wind grid and the profiles are uniform up to the top, so such a top is out of reach of this
    # config (memory); its runs' summaries report their top contacts
    - {s_min: 1.0e+5, set: {wind.top: 20000.0, contact.t_c: 0.004}}
    - {s_min: 1.0e+6, set: {wind.top: 60000.0, contact.t_c: 0.0015}}
  creep:
    s: [2000]
    engine: [lammps, liggghts]
    closure: [mixing_length, fully_rough]
    dump_every: 2.0
resources:
  dem_run: {threads: 1, mem_mb: 8000, runtime: 2880}
  dem_bed: {threads: 1, mem_mb: 8000, runtime: 240}
  analyze_contacts: {threads: 1, mem_mb: 16000, runtime: 240}
