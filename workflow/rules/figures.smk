# One rule per entry of hexresponse.figure_registry; each reads datasets only
# (simulation stays in sample/merge). A new figure needs no edit here.


def figure_inputs(entry):
    """The named inputs of a figure rule: its response group, the Fig 1 state, the analyses."""

    def inputs(wildcards):
        named = {}
        if entry.responses:
            named["responses"] = group_responses(entry.responses)
        if entry.state:
            named["state"] = rules.sample_state.output[0]
        for name in entry.analyses:
            named[name] = getattr(rules, name).output.json
        return named

    return inputs


for entry in wanted(config):

    rule:
        name:
            entry.name
        input:
            unpack(figure_inputs(entry)),
        output:
            pdf=LAYOUT.figure(entry.name, "pdf"),
            png=report(LAYOUT.figure(entry.name, "png"), caption=f"../report/{entry.name}.rst", category="Figures"),
        params:
            name=entry.name,
            settings=entry.params(config),
            code=code_of("figures", "analysis"),
            analyses=list(entry.analyses),
        log:
            LAYOUT.log("figures", entry.name),
        benchmark:
            LAYOUT.benchmark("figures", entry.name)
        script:
            "../scripts/figure.py"
