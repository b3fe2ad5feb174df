# scaling: steady transport rates at s = 200 and 2e4 for the Eq. M1a fits of Fig. 1 (V/s^(1/3) against 1.6, Eq. M1b),
# which the quick config's runs (120-150 time units) are too short to give. The quick config's scenes on
# Delta_x = 100 (~1,050 grains), 600 time units, extended to 900 while Q is not steady; at s = 2e4 (faster launch,
# top 2000, t_c = 0.015), whose Q(t) is slow (long autocorrelation times and transients), 1200 extended to 1800
# (a steady mean needs a window of 20 autocorrelation times); its runs at tau = 0.006-0.01 lose their transport
# (benchmarks/scaling_threshold.py; the fit counts lasting transport only). One s = 2000 run is there because every config
# names a Fig. 3c run with contact dumps (dem.creep; here 6 frames); its fit is the reference set's. Only the fits
# are asked for:
#   .venv/bin/snakemake --profile workflow/profiles/default --configfile workflow/config/scaling.yaml --cores 2 \
#       results/scaling/dem/fit_transport.csv
# (times and results: docs/validation.md, "V at s = 200 and 2e4").
name: scaling
results: results/scaling
model:
  n_tau: 4
dem:
  sweep: workflow/config/sweeps/scaling.tsv
  scene: quick
  set:
    domain.Lx: 100.0
    time.duration: 600.0
    time.max_duration: 900.0
    outputs.restart_every: 100.0
    contact.t_c: 0.03
  overrides:
    # s = 2e4: long runs touch a top of 1000 and are soft at t_c = 0.02 (docs/validation.md, same section)
    - {s_min: 1.0e+4, set: {initial.launch_speed: 15.0, wind.top: 2000.0, contact.t_c: 0.015, time.duration: 1200.0,
                            time.max_duration: 1800.0}}
  creep:
    s: [2000]
    engine: [lammps]
    closure: [mixing_length]
    dump_every: 100.0
