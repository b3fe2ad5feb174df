# quick: the default of `make run`. Complete minimal-model figures (the paper's Fig. 2 grid) and a reduced DEM sweep
# that still shows each DEM figure's physics (workflow/config/sweeps/quick.tsv, 21 runs): four tau at s = 2000 with
# contact dumps (Fig. 3), three tau per group for the Eq. M1 fits of Fig. 1 and 4 (s = 200, 2000, 2e4, 2e5; at
# s = 2000 also the fully rough closure and LIGGGHTS with the Kamath drag law), and s = 2e5 at tau = 0.1 started from
# launched grains and from rest (undersaturated state, Fig. 4b; from rest, no grain moved at tau <= 0.05 in 150-300
# time units: the fluid-entrainment threshold lies far above the impact threshold). One strong-wind creep point,
# s = 200 at tau = 0.25 on a 20 d bed (tau_g(0) ~ 0.25; a 10 d bed eroded at tau = 0.3), gives the Eq. M4 fit of Fig. 3d a
# point near its saturation (a probe measured phi(0) = 0.072, the paper's constants give 0.080); stronger winds turn
# the bed into a sheet flow with no Eq. S10 surface (s = 200 at tau = 0.4, s = 2000 from tau = 0.15).
# Quasi-2D, Delta_x = 60 (~620 grains). Cost measured on the shared 2 cores: a coupled LAMMPS run takes 0.6 ms per
# grain per time unit when the machine is quiet (aeolian dem run smoke: 1040 grains x 120 time units in 78 s) and
# 2.5-3.2 ms when it is loaded (load average 6: two such runs beside other jobs); this sweep is ~1.7e6 grain time units.
name: quick
model:
  n_tau: 16
dem:
  sweep: workflow/config/sweeps/quick.tsv
  scene: quick
  set:
    # measured preset (BENCHMARKS.md, docs/presets.md): Q within 10% of the converged reference (+9.7% +- 8% and
    # +2.8% +- 8% in two runs of the study) at 0.20-0.24x its cost; set first, so the keys below win over it
    preset: fast
    domain.Lx: 60.0
    time.duration: 120.0
    outputs.restart_every: 50.0
  overrides:
    # s >= 1e4: grains respond slowly to the wind (drag time ~ v_s): a faster launch keeps the launched grains
    # saltating; s >= 1e5: hops reach far higher (reflective top 600), the build-up from rest is slow (300 time
    # units), and few grains move, so a thinner bed (6 d) halves the cost
    - {s_min: 1.0e+4, set: {initial.launch_speed: 15.0, time.duration: 150.0}}
    - {s_min: 1.0e+5, set: {initial.launch_speed: 25.0, wind.top: 600.0, time.duration: 300.0, domain.bed_depth: 6.0}}
    - {s_min: 200, s_max: 200, tau_min: 0.2, set: {domain.bed_depth: 20.0, time.duration: 200.0}}
    # s >= 1e5 and tau >= 0.08 (u* >= 126): the fastest grains (~90 sqrt(g d)) would overlap a grain met head on by
    # 1.45 d at t_c = 0.05 (docs/dem.md, "Runs"), and grains were lost through the bed: at dt = t_c/20 in the rest run
    # (t = 131), at dt = t_c/40 in the launch run once LAMMPS ran on pair granular (t = 94.5; fresh clone,
    # 2026-12-16). A stiffer contact, t_c = 0.02 (dt = t_c/20 = 0.001), brings the bound to 0.6 d
    - {s_min: 1.0e+5, tau_min: 0.08, set: {contact.t_c: 0.02}}
  creep:
    s: [2000]
    engine: [lammps]
    closure: [rc7]
    dump_every: 2.0
