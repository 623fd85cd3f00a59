# One rule per figure; each reads datasets only (simulation stays in sample/merge).


rule fig1_model:
    input:
        "results/state/fig1_state.nc",
    output:
        pdf="results/figures/fig1_model.pdf",
        png=report("results/figures/fig1_model.png", caption="../report/fig1_model.rst", category="Figures"),
    log:
        "results/logs/figures/fig1_model.log",
    benchmark:
        "results/benchmarks/figures/fig1_model.tsv"
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/figure.py"


rule fig2_grain_forces:
    output:
        pdf="results/figures/fig2_grain_forces.pdf",
        png=report("results/figures/fig2_grain_forces.png", caption="../report/fig2_grain_forces.rst", category="Figures"),
    log:
        "results/logs/figures/fig2_grain_forces.log",
    benchmark:
        "results/benchmarks/figures/fig2_grain_forces.tsv"
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/figure.py"


rule fig3a_interior_scaling:
    input:
        lambda w: expand("results/response/{case}.nc", case=GROUPS["fig3"]),
    output:
        pdf="results/figures/fig3a_interior_scaling.pdf",
        png=report("results/figures/fig3a_interior_scaling.png", caption="../report/fig3a_interior_scaling.rst", category="Figures"),
    params:
        depths=config["analysis"]["interior_depths"],
    log:
        "results/logs/figures/fig3a_interior_scaling.log",
    benchmark:
        "results/benchmarks/figures/fig3a_interior_scaling.tsv"
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/figure.py"


rule fig3b_edge_collapse:
    input:
        responses=lambda w: expand("results/response/{case}.nc", case=GROUPS["fig3"]),
        collapse="results/analysis/collapse.json",
    output:
        pdf="results/figures/fig3b_edge_collapse.pdf",
        png=report("results/figures/fig3b_edge_collapse.png", caption="../report/fig3b_edge_collapse.rst", category="Figures"),
    log:
        "results/logs/figures/fig3b_edge_collapse.log",
    benchmark:
        "results/benchmarks/figures/fig3b_edge_collapse.tsv"
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/figure.py"


rule fig4a_profiles:
    input:
        lambda w: expand("results/response/{case}.nc", case=GROUPS["fig4a"]),
    output:
        pdf="results/figures/fig4a_profiles.pdf",
        png=report("results/figures/fig4a_profiles.png", caption="../report/fig4a_profiles.rst", category="Figures"),
    params:
        layers=config["figures"]["fig4"]["layers"],
    log:
        "results/logs/figures/fig4a_profiles.log",
    benchmark:
        "results/benchmarks/figures/fig4a_profiles.tsv"
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/figure.py"


rule fig4b_lattice_direction:
    input:
        lambda w: expand("results/response/{case}.nc", case=GROUPS["fig4b"]),
    output:
        pdf="results/figures/fig4b_lattice_direction.pdf",
        png=report("results/figures/fig4b_lattice_direction.png", caption="../report/fig4b_lattice_direction.rst", category="Figures"),
    log:
        "results/logs/figures/fig4b_lattice_direction.log",
    benchmark:
        "results/benchmarks/figures/fig4b_lattice_direction.tsv"
    threads: 1
    resources:
        mem_mb=1000,
    script:
        "../scripts/figure.py"
