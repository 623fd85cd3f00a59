# One job per (packing, chain) and stage; unloaded baselines (F = 0) are packings of their
# own, shared by every F of the same (N, P, p1, p2, wall).
# setup (LP, directions) -> pilot (burn_in sweeps) -> plan (chain length: fixed, or from
# the error target) -> chain.


rule prepare_packing:
    output:
        out("chains/{packing}/setup.npz"),
    params:
        run=lambda w: CHAIN_RUNS[w.packing].chain_params(),
    log:
        out("logs/sample/{packing}/setup.log"),
    benchmark:
        out("benchmarks/sample/{packing}/setup.tsv")
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/prepare_packing.py"


rule sample_pilot:
    input:
        setup=out("chains/{packing}/setup.npz"),
    output:
        out("chains/{packing}/pilot{chain}.nc"),
    params:
        run=lambda w: CHAIN_RUNS[w.packing].chain_params(),
    log:
        out("logs/sample/{packing}/pilot{chain}.log"),
    benchmark:
        out("benchmarks/sample/{packing}/pilot{chain}.tsv")
    threads: 1
    resources:
        mem_mb=1000,
        runtime=lambda w: max(10, int(CHAIN_RUNS[w.packing].burn_in * CHAIN_RUNS[w.packing].case.N ** 3 * 4e-8)),
    script:
        "../scripts/sample_pilot.py"


rule plan_chains:
    input:
        pilots=lambda w: pilot_files(w.packing),
    output:
        out("chains/{packing}/plan.json"),
    params:
        run=lambda w: CHAIN_RUNS[w.packing].params(),
    log:
        out("logs/sample/{packing}/plan.log"),
    benchmark:
        out("benchmarks/sample/{packing}/plan.tsv")
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/plan_chains.py"


rule sample_chain:
    input:
        setup=out("chains/{packing}/setup.npz"),
        pilot=out("chains/{packing}/pilot{chain}.nc"),
        plan=out("chains/{packing}/plan.json"),
    output:
        out("chains/{packing}/chain{chain}.nc"),
    params:
        run=lambda w: CHAIN_RUNS[w.packing].chain_params(),
    log:
        out("logs/sample/{packing}/chain{chain}.log"),
    benchmark:
        out("benchmarks/sample/{packing}/chain{chain}.tsv")
    threads: 1
    resources:
        mem_mb=1000,
        runtime=lambda w: max(10, int((CHAIN_RUNS[w.packing].max_sweeps or CHAIN_RUNS[w.packing].sweeps)
                                      * CHAIN_RUNS[w.packing].case.N ** 3 * 4e-8)),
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
