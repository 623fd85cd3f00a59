rule convergence_table:
    input:
        expand("results/response/{case}.nc", case=list(RUNS)),
    output:
        report("results/convergence.csv", caption="../report/convergence.rst", category="Convergence"),
    log:
        "results/logs/report/convergence.log",
    benchmark:
        "results/benchmarks/report/convergence.tsv"
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/convergence_table.py"
