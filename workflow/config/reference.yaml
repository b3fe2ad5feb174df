# reference: the runs Fig. 3 and the Eq. M4 fit need, resolved (make run CONFIG=reference; ~1 h on 2 cores). s = 2000,
# v_s = 30 (quartz in air), LAMMPS, mixing-length closure, quasi-2D, Delta_x = 400 (~4,200 grains), six tau from
# near threshold to a strongly sheared bed that still has an Eq. S10 surface (tau = 0.12; at 0.15 the bed turns
# into a sheet flow and a grain was lost through it at t = 87.5, t_c = 0.025), 500
# time units (extended to 650 while Q is not steady), contact dumps every 5 time units for mu(Delta, I). Its tables
# and figures are committed in reference/ with their provenance.
name: reference
results: results/reference
model:
  n_tau: 12
dem:
  sweep: workflow/config/sweeps/reference.tsv
  scene: quick
  start: 0.3
  set:
    domain.Lx: 400.0
    time.duration: 500.0
    time.max_duration: 650.0
    outputs.restart_every: 100.0
    contact.t_c: 0.03
  overrides:
    # the fastest grains reach ~100 sqrt(g d) from tau ~ 0.1: a stiffer contact keeps them under the soft bound
    - {tau_min: 0.08, set: {contact.t_c: 0.025}}
    # a strongly sheared bed erodes deeper: 15 d of bed
    - {tau_min: 0.11, set: {domain.bed_depth: 15.0}}
  creep:
    s: [2000]
    engine: [lammps]
    closure: [mixing_length]
    dump_every: 5.0
