rule collapse:
    input:
        lambda w: expand(out("response/{case}.nc"), case=GROUPS["fig3"]),
    output:
        json=out("analysis/collapse.json"),
        csv=out("analysis/collapse.csv"),
    params:
        interior_depths=config["analysis"]["interior_depths"],
        edge_depths=config["analysis"]["edge_depths"],
    log:
        out("logs/analysis/collapse.log"),
    benchmark:
        out("benchmarks/analysis/collapse.tsv")
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/collapse.py"
