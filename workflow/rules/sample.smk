# One job per (packing, chain); unloaded baselines (F = 0) are packings of their own,
# shared by every F of the same (N, P, p1, p2, wall).


rule sample_chain:
    output:
        out("chains/{packing}/chain{chain}.nc"),
    params:
        run=lambda w: CHAIN_RUNS[w.packing].params(),
    log:
        out("logs/sample/{packing}/chain{chain}.log"),
    benchmark:
        out("benchmarks/sample/{packing}/chain{chain}.tsv")
    threads: 1
    resources:
        mem_mb=1000,
        runtime=lambda w: max(10, int(CHAIN_RUNS[w.packing].sweeps * CHAIN_RUNS[w.packing].case.N ** 3 * 4e-8)),
    script:
        "../scripts/sample_chain.py"


rule sample_state:
    output:
        out("state/fig1_state.nc"),
    params:
        run=config["figures"]["fig1"],
    log:
        out("logs/sample/fig1_state.log"),
    benchmark:
        out("benchmarks/sample/fig1_state.tsv")
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/sample_state.py"
