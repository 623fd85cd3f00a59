def pilot_files(packing):
    return expand(out("chains/{packing}/pilot{chain}.nc"), packing=packing, chain=range(CHAIN_RUNS[packing].chains))


def chain_files(packing):
    return expand(out("chains/{packing}/chain{chain}.nc"), packing=packing, chain=range(CHAIN_RUNS[packing].chains))


def baseline_files(case):
    run = RUNS[case]
    return chain_files(run.case.unloaded().name) if run.case.p2 > 0 else []


rule merge_response:
    input:
        loaded=lambda w: chain_files(w.case),
        unloaded=lambda w: baseline_files(w.case),
    output:
        out("response/{case}.nc"),
    params:
        run=lambda w: RUNS[w.case].params(),
    log:
        out("logs/merge/{case}.log"),
    benchmark:
        out("benchmarks/merge/{case}.tsv")
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/merge_response.py"
