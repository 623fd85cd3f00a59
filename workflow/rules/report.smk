rule convergence_table:
    input:
        expand(out("response/{case}.nc"), case=list(RUNS)),
    output:
        report(out("convergence.csv"), caption="../report/convergence.rst", category="Convergence"),
    log:
        out("logs/report/convergence.log"),
    benchmark:
        out("benchmarks/report/convergence.tsv")
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/convergence_table.py"
