# One job per (packing, chain) and stage, but one for the setup and pilots of a packing whose
# pilots are short; unloaded baselines (F = 0) are packings of their own, shared by every F of
# the same (N, P, p1, p2, wall).
# setup (hull, directions; a loaded packing under pressure takes its baseline's direction
# set) and pilots (burn_in sweeps per chain from dispersed starts; in the setup's job where
# together they are short, since a job's start-up, about 1.5 s, was most of a short pilot's
# time; else a job per chain, `cost.pilots_apart`) -> chain (its length: fixed, or from the
# error and ESS targets and the pilots; each chain's job plans it, a fraction of a second,
# rather than a job of its own) -> extension plan (a second round where the chains missed a
# target; a checkpoint) -> extension, only where it planned extra sweeps (`extension_files`),
# so a packing that converged in the first round runs no further job.


rule prepare_packing:
    input:
        baseline=lambda w: shared_setup(w.packing),
    output:
        setup=LAYOUT.setup(),
        pilots=directory(LAYOUT.pilots()),
    wildcard_constraints:
        packing=packings_matching(apart=False),
    params:
        run=lambda w: CHAIN_RUNS[w.packing].chain_spec().params(),
        chains=lambda w: CHAIN_RUNS[w.packing].chains,
    log:
        LAYOUT.log("sample", "{packing}/setup"),
    benchmark:
        LAYOUT.benchmark("sample", "{packing}/setup")
    resources:
        **prepare_resources(),
    priority: setup_priority()
    script:
        "../scripts/prepare_packing.py"


# The same job where each pilot is a job of its own: the setup only.
use rule prepare_packing as prepare_setup with:
    output:
        setup=LAYOUT.setup(),
    wildcard_constraints:
        packing=packings_matching(apart=True),


rule pilot_chain:
    input:
        setup=rules.prepare_setup.output.setup,
    output:
        LAYOUT.pilot(),
    wildcard_constraints:
        packing=packings_matching(apart=True),
    params:
        run=lambda w: CHAIN_RUNS[w.packing].chain_spec().params(),
    log:
        LAYOUT.log("sample", "{packing}/pilot{chain}"),
    benchmark:
        LAYOUT.benchmark("sample", "{packing}/pilot{chain}")
    resources:
        **chain_resources(pilot_seconds),
    priority: pilot_priority()
    script:
        "../scripts/pilot_chain.py"


rule sample_chain:
    input:
        setup=LAYOUT.setup(),
        pilots=lambda w: pilot_inputs(w.packing),
    output:
        LAYOUT.chain(),
    params:
        run=lambda w: CHAIN_RUNS[w.packing].params(),
    log:
        LAYOUT.log("sample", "{packing}/chain{chain}"),
    benchmark:
        LAYOUT.benchmark("sample", "{packing}/chain{chain}")
    resources:
        **chain_resources(longest_chain_seconds),
    priority: chain_priority()
    script:
        "../scripts/sample_chain.py"


checkpoint plan_extension:
    input:
        chains=lambda w: chain_files(w.packing),
    output:
        plan=LAYOUT.extension_plan(),
        summary=LAYOUT.production_summary(),
    params:
        run=lambda w: CHAIN_RUNS[w.packing].params(),
    log:
        LAYOUT.log("sample", "{packing}/extension_plan"),
    benchmark:
        LAYOUT.benchmark("sample", "{packing}/extension_plan")
    # as its packing's chains: a second round starts when they end, not after every other chain
    priority: chain_priority()
    script:
        "../scripts/plan_extension.py"


rule extend_chain:
    input:
        setup=LAYOUT.setup(),
        chain=rules.sample_chain.output[0],
        plan=rules.plan_extension.output.plan,
    output:
        LAYOUT.extension(),
    params:
        run=lambda w: CHAIN_RUNS[w.packing].chain_spec().params(),
    log:
        LAYOUT.log("sample", "{packing}/extension{chain}"),
    benchmark:
        LAYOUT.benchmark("sample", "{packing}/extension{chain}")
    resources:
        **chain_resources(longest_chain_seconds),
    priority: chain_priority()
    script:
        "../scripts/extend_chain.py"


rule sample_state:
    output:
        LAYOUT.state(),
    params:
        run=config["figures"]["fig1"],
    log:
        LAYOUT.log("sample", "fig1_state"),
    benchmark:
        LAYOUT.benchmark("sample", "fig1_state")
    script:
        "../scripts/sample_state.py"
