rule collapse:
    input:
        lambda w: expand("results/response/{case}.nc", case=GROUPS["fig3"]),
    output:
        json="results/analysis/collapse.json",
        csv="results/analysis/collapse.csv",
    params:
        interior_depths=config["analysis"]["interior_depths"],
        edge_depths=config["analysis"]["edge_depths"],
    log:
        "results/logs/analysis/collapse.log",
    benchmark:
        "results/benchmarks/analysis/collapse.tsv"
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/collapse.py"
