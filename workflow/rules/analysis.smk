# The scaling collapse of the p2 = 0 cases (Fig 3's group).


rule collapse:
    input:
        group_responses("fig3"),
    output:
        json=LAYOUT.collapse("json"),
        csv=LAYOUT.collapse("csv"),
    params:
        interior_depths=config["analysis"]["interior_depths"],
        edge_depths=config["analysis"]["edge_depths"],
    log:
        LAYOUT.log("analysis", "collapse"),
    benchmark:
        LAYOUT.benchmark("analysis", "collapse")
    script:
        "../scripts/collapse.py"
