# One rule per figure; each reads datasets only (simulation stays in sample/merge).


rule fig1_model:
    input:
        out("state/fig1_state.nc"),
    output:
        pdf=out("figures/fig1_model.pdf"),
        png=report(out("figures/fig1_model.png"), caption="../report/fig1_model.rst", category="Figures"),
    log:
        out("logs/figures/fig1_model.log"),
    benchmark:
        out("benchmarks/figures/fig1_model.tsv")
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/figure.py"


rule fig2_grain_forces:
    output:
        pdf=out("figures/fig2_grain_forces.pdf"),
        png=report(out("figures/fig2_grain_forces.png"), caption="../report/fig2_grain_forces.rst", category="Figures"),
    log:
        out("logs/figures/fig2_grain_forces.log"),
    benchmark:
        out("benchmarks/figures/fig2_grain_forces.tsv")
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/figure.py"


rule fig3a_interior_scaling:
    input:
        lambda w: expand(out("response/{case}.nc"), case=GROUPS["fig3"]),
    output:
        pdf=out("figures/fig3a_interior_scaling.pdf"),
        png=report(out("figures/fig3a_interior_scaling.png"), caption="../report/fig3a_interior_scaling.rst", category="Figures"),
    params:
        depths=config["analysis"]["interior_depths"],
    log:
        out("logs/figures/fig3a_interior_scaling.log"),
    benchmark:
        out("benchmarks/figures/fig3a_interior_scaling.tsv")
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/figure.py"


rule fig3b_edge_collapse:
    input:
        responses=lambda w: expand(out("response/{case}.nc"), case=GROUPS["fig3"]),
        collapse=out("analysis/collapse.json"),
    output:
        pdf=out("figures/fig3b_edge_collapse.pdf"),
        png=report(out("figures/fig3b_edge_collapse.png"), caption="../report/fig3b_edge_collapse.rst", category="Figures"),
    log:
        out("logs/figures/fig3b_edge_collapse.log"),
    benchmark:
        out("benchmarks/figures/fig3b_edge_collapse.tsv")
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/figure.py"


rule fig4a_profiles:
    input:
        lambda w: expand(out("response/{case}.nc"), case=GROUPS["fig4a"]),
    output:
        pdf=out("figures/fig4a_profiles.pdf"),
        png=report(out("figures/fig4a_profiles.png"), caption="../report/fig4a_profiles.rst", category="Figures"),
    params:
        layers=config["figures"]["fig4"]["layers"],
    log:
        out("logs/figures/fig4a_profiles.log"),
    benchmark:
        out("benchmarks/figures/fig4a_profiles.tsv")
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/figure.py"


rule fig4b_lattice_direction:
    input:
        lambda w: expand(out("response/{case}.nc"), case=GROUPS["fig4b"]),
    output:
        pdf=out("figures/fig4b_lattice_direction.pdf"),
        png=report(out("figures/fig4b_lattice_direction.png"), caption="../report/fig4b_lattice_direction.rst", category="Figures"),
    log:
        out("logs/figures/fig4b_lattice_direction.log"),
    benchmark:
        out("benchmarks/figures/fig4b_lattice_direction.tsv")
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/figure.py"
