# JSON schema of the workflow configuration (workflow/config/{smoke,quick,paper}.yaml).
# Defaults live here, not in the rules: snakemake.utils.validate(config, "schema.yaml") fills them in.
# Natural units throughout (grain diameter, grain density, buoyancy-reduced gravity).
$schema: "https://json-schema.org/draft/2020-12/schema"
description: aeolian workflow configuration
type: object
additionalProperties: false
required: [name]
properties:
  name:
    type: string
    description: label of this configuration (smoke, quick, paper); printed in the report
  lab_data:
    type: string
    default: ../shared/data/lab_transport.csv
    description: laboratory transport rates in natural units (Creyssels et al. 2009, Ho et al. 2011) drawn beside the DEM in Figs. 1 and 4; relative to the project root
  results:
    type: string
    default: results
    description: output directory, relative to the working directory
  model:
    type: object
    default: {}
    additionalProperties: false
    description: minimal two-species saltation model (no DEM)
    properties:
      vs:
        type: array
        items: {type: number, exclusiveMinimum: 0}
        minItems: 1
        default: [31.6227766, 100.0, 316.227766, 1000.0]
        description: terminal settling velocities v_s of the Fig. 2 grid (10^1.5 .. 10^3)
      k:
        type: array
        items: {type: integer, minimum: 0}
        minItems: 1
        default: [0, 1, 2, 3, 4, 5, 6]
        description: s = 4^k v_s^2 / 10 (Fig. 2 grid)
      n_tau:
        type: integer
        minimum: 2
        default: 16
        description: shear stresses per (s, v_s), log-spaced from tau_c
      tau_max_factor:
        type: number
        exclusiveMinimum: 1
        default: 10
        description: sweep tau up to this multiple of tau_t
      phase_line:
        type: object
        default: {}
        additionalProperties: false
        description: Fig. S2 (paper s = 4^6 10^2, v_s^2 = 10^3)
        properties:
          s: {type: number, exclusiveMinimum: 1, default: 409600.0}
          vs: {type: number, exclusiveMinimum: 0, default: 31.6227766}
          tau_factor: {type: number, exclusiveMinimum: 0, default: 3.0, description: "tau / tau_t (must exceed tau_c / tau_t = 2.31 here for two R = 1 states)"}
      stability:
        type: object
        default: {}
        additionalProperties: false
        description: Fig. S3 (paper s = 4^4 10^3, v_s^2 = 10^4, tau = 8 tau_t)
        properties:
          s: {type: number, exclusiveMinimum: 1, default: 256000.0}
          vs: {type: number, exclusiveMinimum: 0, default: 100.0}
          tau_factor: {type: number, exclusiveMinimum: 0, default: 8.0}
  dem:
    type: object
    default: {}
    additionalProperties: false
    description: grain-scale sand-transport runs
    properties:
      enabled:
        type: boolean
        default: true
        description: false builds only the model figures (Fig. 2, S1-S3)
      sweep:
        type: string
        default: workflow/config/sweeps/quick.tsv
        description: TSV table, one run per row, columns s, v_s, tau, drag, closure, engine, init and (optional) domain
      scene:
        type: string
        default: quick
        description: base scene, an example name (smoke, quick, paper) or a scene YAML file
      set:
        type: object
        default: {}
        description: "scene keys overridden for every run (key -> value), e.g. {duration: 400}"
        additionalProperties:
          type: [number, string, boolean]
      overrides:
        type: array
        default: []
        description: scene keys set for the runs whose s lies in [s_min, s_max] and tau in [tau_min, tau_max] (e.g. a higher top and launch for high s, a deeper bed for a strong wind)
        items:
          type: object
          additionalProperties: false
          required: [set]
          properties:
            s_min: {type: number, default: 0}
            s_max: {type: number, default: 1.0e+300}
            tau_min: {type: number, default: 0}
            tau_max: {type: number, default: 1.0e+300}
            set:
              type: object
              additionalProperties:
                type: [number, string, boolean]
      domains:
        type: object
        default: {quasi2d: {}}
        description: "named domains the sweep table's `domain` column picks: name -> scene keys (quasi2d: the base scene's, no keys; e.g. kamath3d: {domain.kind: 3d, domain.Lx: 200, domain.Ly: 8})"
        additionalProperties:
          type: object
          additionalProperties:
            type: [number, string, boolean]
      creep:
        type: object
        default: {}
        additionalProperties: false
        description: runs that write per-atom and per-contact dumps for Fig. 3c (all others write none)
        properties:
          s:
            type: array
            items: {type: number, exclusiveMinimum: 1}
            default: [2000]
            description: density ratios whose runs dump contacts
          engine:
            type: array
            items: {type: string, enum: [lammps, liggghts]}
            default: [lammps]
          closure:
            type: array
            items: {type: string, enum: [mixing_length, fully_rough]}
            default: [mixing_length]
          domain:
            type: array
            items: {type: string}
            default: [quasi2d]
            description: the domains (dem.domains names) whose runs dump (Fig. 3 is quasi-2D)
          dump_every:
            type: number
            exclusiveMinimum: 0
            default: 2.0
            description: time between dump frames (natural time units)
      start:
        type: number
        minimum: 0
        default: 0.5
        description: fraction of a run's duration before its in-situ profiles and dumps start (outputs.profiles.start); the series means find their own steady window (aeolian.dem.record)
      profile_every:
        type: number
        exclusiveMinimum: 0
        default: 0.05
        description: time between in-situ profile samples (no dump needed); dense sampling keeps the Eq. S10 surface (maximum of p_g^k d<v_x>/dz) out of the noise of the sparse saltation layer
      dz:
        type: number
        exclusiveMinimum: 0
        default: 0.25
        description: height bin width of profiles (grain diameters)
      ranks:
        type: object
        default: {}
        additionalProperties: false
        description: "MPI ranks of one LAMMPS run (docs/mpi.md): ceil(grains / grains_per_rank), at most `max`; a sweep table's optional column `ranks` overrides it per row; LIGGGHTS runs take 1. The workstation profile never gives a run more ranks than --cores"
        properties:
          grains_per_rank:
            type: integer
            minimum: 1
            default: 1000
            description: "grains per rank of the rule of thumb: ~80% parallel efficiency in the scaling model with this machine's (loaded) MPI latency, half at ~200 (docs/mpi.md)"
          max:
            type: integer
            minimum: 1
            default: 1
            description: "the most ranks a run takes (1: every run on one rank, as in the quick, smoke and reference configs)"
          launcher:
            type: string
            default: mpiexec
            description: "what starts the ranks: mpiexec = the mpich wheel's Hydra (under a SLURM allocation it starts its ranks through SLURM); any other text replaces it (e.g. 'srun --mpi=pmi2'; -n N is appended)"
      engine_threads:
        type: integer
        minimum: 1
        default: 1
        description: "threads (OpenMP) given to one LAMMPS run; keep 1: the transport decks' pair granular has no OpenMP variant and LIGGGHTS runs one thread, so more threads only add CPU time (BENCHMARKS.md, OpenMP)"
  fits:
    type: object
    default: {}
    additionalProperties: false
    properties:
      min_runs_per_group:
        type: integer
        minimum: 3
        default: 3
        description: runs at one (s, v_s, drag, closure, engine) needed to fit tau_t and V (3 parameters of Eq. M1 need >= 3)
  resources:
    type: object
    default: {}
    description: per-rule resources, rule name -> {threads, mem_mb, runtime (minutes)}; absent rules use the defaults in workflow/rules/common.smk
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        threads: {type: integer, minimum: 1}
        mem_mb: {type: integer, minimum: 1}
        runtime: {type: integer, minimum: 1}
