# Grain-scale runs: one shared bed per (engine, bed keys) -> one coupled run per sweep-table row.
# A run's folder name carries all its parameters (Paramspace); only the Fig. 3c runs (dem.creep) write dumps.


rule dem_scene:
    """Scene of one run: base scene + dem.set + dem.overrides + the sweep row + its outputs."""
    output:
        f"{RESULTS}/dem/scenes/{{run}}.yaml",
    log:
        f"{RESULTS}/logs/dem_scene/{{run}}.log",
    params:
        base=DEMCFG["scene"],
        sets=lambda wc: RUN_INFO[wc.run]["sets"],
        digest=lambda wc: RUN_INFO[wc.run]["digest"],
    priority: dem_run_priority
    conda:
        "../envs/aeolian.yaml"
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "aeolian dem scene --from {params.base} {params.sets} --out {output} > {log} 2>&1"


rule dem_bed:
    """Bed preparation (settling, then a data file), shared by every run with the same engine and bed keys. Made
    from the base scene with the keys of one of its runs (any run on this bed gives the same bed), so adding or
    removing runs never redoes a bed."""
    output:
        f"{RESULTS}/dem/beds/{{bed}}/bed.json",
    log:
        f"{RESULTS}/logs/dem_bed/{{bed}}.log",
    params:
        engine=lambda wc: wc.bed.split("-")[0],
        root=lambda wc, output: str(Path(output[0]).parent.parent),
    priority: dem_bed_priority
    conda:
        "../envs/aeolian.yaml"
    threads: res("dem_bed", "threads")
    resources:
        mem_mb=res("dem_bed", "mem_mb"),
        runtime=res("dem_bed", "runtime"),
    run:
        sets = RUN_INFO[BED_SCENE[wildcards.bed]]["sets"]  # not a param: it may come from another run next time
        shell(f"aeolian dem bed {BASE_SCENE} {sets} --engine {{params.engine}} --out {{params.root}} > {{log}} 2>&1")


rule dem_run:
    """One coupled DEM run; summary.json is written last, restarts let an interrupted run resume. A run that ends
    without a steady mean (exit 4: window too short, 5: not steady; aeolian.dem.record) still has its summary, with
    the status: the job succeeds and the report lists the run.

    A LAMMPS run takes RUN_INFO's ranks (config dem.ranks, or the sweep row's column; docs/mpi.md): threads = ranks x
    engine_threads, which the local scheduler caps at --cores, and the run gets the ranks that fit in what it was
    given (the --ranks of params.omp), so a workstation is never oversubscribed; on SLURM, tasks = ranks and mpi (the launcher)
    make the job one allocation of `tasks` tasks of cpus_per_task cores (executor plugin: --ntasks, --cpus-per-task),
    whose ranks the launcher starts inside it. One rank: no launcher, the serial path."""
    input:
        scene=f"{RESULTS}/dem/scenes/{{run}}.yaml",
        bed=lambda wc: f"{RESULTS}/dem/beds/{RUN_INFO[wc.run]['bed']}/bed.json",
    output:
        summary=f"{RESULTS}/dem/runs/{{run}}/summary.json",
        series=f"{RESULTS}/dem/runs/{{run}}/series.csv",
        profiles=f"{RESULTS}/dem/runs/{{run}}/profiles.csv",
    log:
        f"{RESULTS}/logs/dem_run/{{run}}.log",
    params:
        engine=lambda wc: RUN_INFO[wc.run]["engine"],
        beds=lambda wc, input: str(Path(input.bed).parent.parent),
        rundir=lambda wc, output: str(Path(output.summary).parent),
        stale=str(BASE / "workflow" / "scripts" / "clear_stale_run.py"),
        # the engine's options: --omp N with more than one thread per rank, --ranks N (and --mpi-launcher) with more
        # than one rank; '' for one rank of one thread. One param under its old name, so that the shell text and
        # params of a one-rank run are those of before ranks existed: Snakemake reruns a job whose code or params
        # changed, and finished runs must not be redone
        omp=lambda wc, threads: dem_run_options(wc.run, threads),
    priority: dem_run_priority
    conda:
        "../envs/aeolian.yaml"
    threads: lambda wc: RUN_INFO[wc.run]["ranks"] * res("dem_run", "threads")
    resources:
        mem_mb=res("dem_run", "mem_mb"),
        runtime=res("dem_run", "runtime"),
        tasks=lambda wc: RUN_INFO[wc.run]["ranks"],
        cpus_per_task=res("dem_run", "threads"),
        mpi=lambda wc: DEMCFG["ranks"]["launcher"] if RUN_INFO[wc.run]["ranks"] > 1 else "",
    shell:
        "python {params.stale} {input.scene} {params.engine} {params.rundir} "
        "> {log} 2>&1 && "
        "aeolian dem run {input.scene} --engine {params.engine} --beds {params.beds} --out {params.rundir} "
        "--no-progress {params.omp} >> {log} 2>&1 || {{ rc=$?; [ $rc -eq 4 ] || [ $rc -eq 5 ]; }}"


rule dem_plan:
    """What the config's DEM runs will cost, before any of them runs: one row per run (engine, grains, step,
    duration and the cap of its extension, ranks) with its CPU hours at the measured coupled cost per step,
    a n + s (n grains; a and s of benchmarks/results/mpi_model.json, docs/mpi.md "Scaling"), and its
    wall hours on its ranks at perfect scaling. A lower bound where the box is tall (s >= 2e5: neighbour rebuilds
    over a top of 1e4-6e4 d) or the contacts are dumped; the log prints the totals."""
    output:
        f"{RESULTS}/dem/plan.csv",
    log:
        f"{RESULTS}/logs/dem_plan.log",
    params:
        cost=str(COST_MODEL),
        runs=plan_rows(),
    localrule: True
    conda:
        "../envs/aeolian.yaml"
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/plan.py"
