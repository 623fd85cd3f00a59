# Chains of one case (and of its shared baseline) -> the response dataset.


rule merge_response:
    input:
        loaded=lambda w: chain_files(w.case),
        loaded_extensions=lambda w: extension_files(w.case),
        unloaded=lambda w: chain_files(baseline(w.case)) if baseline(w.case) else [],
        unloaded_extensions=lambda w: extension_files(baseline(w.case)) if baseline(w.case) else [],
        loaded_plan=lambda w: extension_plan(w.case),
        unloaded_plan=lambda w: extension_plan(baseline(w.case)) if baseline(w.case) else [],
        loaded_summary=lambda w: production_summary(w.case),
        unloaded_summary=lambda w: production_summary(baseline(w.case)) if baseline(w.case) else [],
    output:
        LAYOUT.response(),
    params:
        run=lambda w: RUNS[w.case].params(),
    log:
        LAYOUT.log("merge", "{case}"),
    benchmark:
        LAYOUT.benchmark("merge", "{case}")
    resources:
        **merge_resources(),
    script:
        "../scripts/merge_response.py"
