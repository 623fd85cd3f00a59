# One row per case: converged or not, R-hat, ESS, CPU time, error target met or not.


rule convergence_table:
    input:
        expand(rules.merge_response.output[0], case=list(RUNS)),
    output:
        report(LAYOUT.convergence(), caption="../report/convergence.rst", category="Convergence"),
    log:
        LAYOUT.log("report", "convergence"),
    benchmark:
        LAYOUT.benchmark("report", "convergence")
    script:
        "../scripts/convergence_table.py"
