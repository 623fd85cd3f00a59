def chain_files(packing):
    return expand("results/chains/{packing}/chain{chain}.nc", packing=packing, chain=range(CHAIN_RUNS[packing].chains))


def baseline_files(case):
    run = RUNS[case]
    return chain_files(run.case.unloaded().name) if run.case.p2 > 0 else []


rule merge_response:
    input:
        loaded=lambda w: chain_files(w.case),
        unloaded=lambda w: baseline_files(w.case),
    output:
        "results/response/{case}.nc",
    params:
        run=lambda w: RUNS[w.case].params(),
    log:
        "results/logs/merge/{case}.log",
    benchmark:
        "results/benchmarks/merge/{case}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/merge_response.py"
