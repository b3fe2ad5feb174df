# JSON schema of one row of a DEM sweep table (TSV, read with pandas, one run per row).
# Every column but `domain` is required (a table without it runs on the base scene's domain, `quasi2d`); the run's
# folder name is built from all of them (snakemake.utils.Paramspace).
$schema: "https://json-schema.org/draft/2020-12/schema"
description: one DEM run of a sweep table
type: object
additionalProperties: false
required: [s, v_s, tau, drag, closure, engine, init, domain]
properties:
  s:
    type: number
    exclusiveMinimum: 1
    description: particle-fluid density ratio (s > 1)
  v_s:
    type: number
    exclusiveMinimum: 0
    description: terminal settling velocity in sqrt(g~ d); sets nu through the drag law (Eq. S1)
  tau:
    type: number
    exclusiveMinimum: 0
    description: wind shear stress u*^2 / s (natural units)
  drag:
    type: string
    enum: [duran, kamath]
    description: drag law of Eq. S1, duran = [Re_c, C_d_inf, m] = [24, 0.5, 2], kamath = [32, 1, 1.5]
  closure:
    type: string
    enum: [mixing_length, fully_rough]
    description: wind closure (the scene's wind.closure), mixing_length = Eq. S2 (R_c = 7), fully_rough = the Prandtl closure l_m = kappa (z - z_s)
  engine:
    type: string
    enum: [lammps, liggghts]
  init:
    type: string
    enum: [launch, rest]
    description: initial condition, launch = grains launched into the wind, rest = bed at rest
  ranks:
    type: integer
    minimum: 1
    description: "optional column: MPI ranks of this run (LAMMPS only), overriding the config's rule of thumb dem.ranks; not part of the run's folder name (a run resumes on any rank count)"
  domain:
    type: string
    pattern: "^[A-Za-z0-9]+$"
    description: the run's domain, a name of config key dem.domains (quasi2d = the base scene's; e.g. kamath3d, the 3D box of Kamath et al. 2022)
