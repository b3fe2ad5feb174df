# quick: the default of `make run`. Complete minimal-model figures (the paper's Fig. 2 grid) and a reduced DEM sweep
# that still shows each DEM figure's physics (workflow/config/sweeps/quick.tsv): four tau at s = 2000 with contact
# dumps (Fig. 3), three tau per group for the Eq. M1 fits of Figs. 1 and 4 (s = 200, 2000, 2e4, 2e5; at s = 2000 also
# the fully rough closure at the same tau as the mixing length, LIGGGHTS with the Kamath drag law, and a small 3D
# box), and s = 2e5 at tau = 0.1 started from launched grains and from rest (undersaturated state, Fig. 4b). One
# strong-wind creep point, s = 200 at tau = 0.25 on a 20 d bed, gives the Eq. M4 fit of Fig. 3d a point near its
# saturation; stronger winds turn the bed into a sheet flow with no Eq. S10 surface.
# Quasi-2D, Delta_x = 60 (~620 grains). Contacts stiff enough for each band's fastest grains: no run's head-on
# overlap at its fastest grain (summary.json: head_on_overlap) above 1 d, the soft-contact bound; reflective tops
# above every band's highest hops (summary.json: top contact). Both measured in docs/dem.md, "Runs".
name: quick
model:
  n_tau: 16
dem:
  sweep: workflow/config/sweeps/quick.tsv
  scene: quick
  set:
    domain.Lx: 60.0
    time.duration: 120.0
    outputs.restart_every: 50.0
    contact.t_c: 0.03
  domains:
    # the 3D box of Kamath et al. 2022 (200 x 8), reduced to 30 x 6 with a 6 d bed (~1,100 grains)
    kamath3d: {domain.kind: 3d, domain.Lx: 30.0, domain.Ly: 6.0, domain.bed_depth: 6.0}
  overrides:
    # s = 2000, tau >= 0.06: the fastest grains reach ~110 sqrt(g d); t_c = 0.025 keeps them under the bound
    - {s_min: 2000, s_max: 2000, tau_min: 0.06, set: {contact.t_c: 0.025}}
    # s >= 1e4: grains respond slowly to the wind (drag time ~ v_s): a faster launch keeps the launched grains
    # saltating; hops reach higher, grains ~150 sqrt(g d) (t_c = 0.02); a lower top than 2000 lowers Q at s = 2e4
    # (docs/validation.md, "V at s = 200 and 2e4")
    - {s_min: 1.0e+4, set: {initial.launch_speed: 15.0, time.duration: 150.0, wind.top: 2000.0, contact.t_c: 0.02}}
    # s >= 1e5: hops beyond 6000 d (top 10000; a higher top lets grains rise into a faster wind, so the fastest
    # grains grow with it), grains ~250 sqrt(g d) (t_c = 0.01), few grains move, so a thinner bed (6 d) halves the
    # cost; from tau = 0.03 grains reach ~350 sqrt(g d) (t_c = 0.007), at tau = 0.1 ~550 (t_c = 0.005). The tall
    # box's empty neighbour bins are most of its cost (BENCHMARKS.md, "Neighbour bins"): these four runs are most of
    # make run's CPU time, so they run 200 time units, over which the run from rest builds up to the launched run's
    # Q; neither is steady at 200 or 300 (docs/validation.md, "The quick config")
    - {s_min: 1.0e+5, set: {initial.launch_speed: 25.0, wind.top: 10000.0, time.duration: 200.0, domain.bed_depth: 6.0,
                            contact.t_c: 0.01}}
    - {s_min: 1.0e+5, tau_min: 0.03, set: {contact.t_c: 0.007}}
    - {s_min: 1.0e+5, tau_min: 0.08, set: {contact.t_c: 0.005}}
    - {s_min: 200, s_max: 200, tau_min: 0.2, set: {domain.bed_depth: 20.0, time.duration: 200.0}}
  creep:
    s: [2000]
    engine: [lammps]
    closure: [mixing_length]
    dump_every: 2.0
