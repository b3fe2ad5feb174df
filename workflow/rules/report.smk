# results/report.md: every figure with the fitted numbers next to the paper's.


rule report:
    input:
        figures=ALL_FIGURES,
        model=f"{RESULTS}/model/sweep.csv",
        phase_line=f"{RESULTS}/model/phase_line.csv",
        dem=(
            [
                f"{RESULTS}/dem/runs.csv",
                f"{RESULTS}/dem/fit_transport.csv",
                f"{RESULTS}/dem/fit_splash.json",
                f"{RESULTS}/dem/fit_rheology.json",
                f"{RESULTS}/dem/focal.json",
            ]
            if DEM
            else []
        ),
        summaries=expand(f"{RESULTS}/dem/runs/{{run}}/summary.json", run=RUN_IDS),  # the runs' statuses
        lab=LAB_DATA,
        calibration=ERROR_CALIBRATION,
    output:
        f"{RESULTS}/report.md",
    log:
        f"{RESULTS}/logs/report.log",
    params:
        name=config["name"],
        creep_runs=CREEP_IDS,
        rundirs=[run_dir(r) for r in RUN_IDS],
    conda:
        "../envs/aeolian.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/report.py"
