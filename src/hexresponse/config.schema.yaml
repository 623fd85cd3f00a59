$schema: "https://json-schema.org/draft/2020-12/schema"
description: >-
  hexresponse configuration: the grid of cases, how each is sampled, the analysis depths
  and which cases each figure draws. Checked by hexresponse.grid.validate_config before any
  job (snakemake, the output checker and the tests all go through it); the physics checks that
  a schema cannot express (odd P, feasible loads, max_sweeps >= sweeps) follow in hexresponse.grid.
type: object
required: [cases, analysis, figures]
additionalProperties: false

$defs:
  case:
    type: object
    $ref: "#/$defs/settings"
    required: [N, p1, p2, F]
    properties:
      N: {type: integer, minimum: 1, description: layers below the top one (N + 1 layers)}
      P: {type: integer, minimum: 3, description: "grains in even layers, odd (default 2N + 1)"}
      p1: {type: number, minimum: 0, description: side pressure}
      p2: {type: number, minimum: 0, description: top pressure}
      F: {type: number, exclusiveMinimum: 0, description: "point overload on the top grain (0, j0)"}
      right_wall: {type: string, enum: [rigid, piston], description: "rigid: a free reaction >= 0; piston: p1"}
      mu: {type: number, minimum: 0, maximum: 1.0e+6, description: "Coulomb friction between grains, |t| <= mu n (default 0: frictionless, exactly the frictionless model); walls and floor stay frictionless; needs hitandrun; 1e6 is the no-sliding limit to ~1e-6"}
    unevaluatedProperties: false
  sampler:
    type: string
    enum: [auto, metropolis, hitandrun]
    description: "auto: metropolis for p2 = 0 with a rigid wall, hitandrun otherwise"
  settings:
    description: "sampling settings; each has a default here (the command line's too), `sampling` overrides it for every case, and a preset or a case overrides any of them"
    type: object
    properties:
      sampler: {$ref: "#/$defs/sampler", default: auto}
      chains: {type: integer, minimum: 2, default: 4, description: independent chains per packing (error bars need at least 2)}
      sweeps: {type: integer, minimum: 32, default: 2048, description: "the shortest production chain, in sweeps"}
      burn_in: {type: integer, minimum: 32, default: 512, description: "sweeps of the pilot chain, which burns the chain in and plans its length"}
      batches: {type: integer, minimum: 32, default: 1024, description: 'the fewest batch means stored per production chain (the plan may store more, planning.chain_layout)'}
      seed: {type: integer, minimum: 0, default: 2026, description: "user seed; each chain's stream derives from it, the grid point and the chain index"}
      target_abs_err: {type: [number, "null"], exclusiveMinimum: 0, default: null, description: "standard error wanted on every G; chains are planned from the pilot"}
      target_rel_err: {type: [number, "null"], exclusiveMinimum: 0, default: null, description: "relative error wanted on the collapse values (p2 = 0 cases)"}
      max_sweeps: {type: integer, minimum: 32, default: 200000, description: "cap on the planned sweeps per chain, extensions included"}
      max_work: {type: [number, "null"], exclusiveMinimum: 0, default: null, description: "cap on the planned grain or contact updates per chain (sweeps x the engine's work per sweep): cheap chains may run longer than costly ones"}
      target_ess: {type: [number, "null"], exclusiveMinimum: 0, default: null, description: "bulk ESS wanted on every grain; planned with the error target (docs/statistics.md)"}
      sideways_flow_layers: {type: integer, minimum: 1, default: 12, description: "at p2 = 0 with sliding friction above tan 30 degrees (1/sqrt(3) <= mu < 3), the billiard flow runs up to this N at mu <= 1 and, where the contacts reflect less (mu = 1.5 to 3), as far as a sweep costs no more; the chords alone past it, which do not mix such a case (NOT CONVERGED); the flow's reflections, and so its sweep's cost, grow faster than e^(N/2) (docs/statistics.md, the slow modes; record sideways_reflections in docs/performance.md)"}
  depth:
    type: number
    exclusiveMinimum: 0
    maximum: 1
    description: reduced depth z = i/N

properties:
  results_dir: {type: string, description: where every output goes (default results)}
  limits:
    type: object
    description: "budgets a case must fit before any job runs (hexresponse.cost estimates each case from its size)"
    additionalProperties: false
    properties:
      memory_mb: {type: [number, "null"], exclusiveMinimum: 0, description: "peak memory of any one job (default: 90% of this machine's)"}
      cpu_hours: {type: [number, "null"], exclusiveMinimum: 0, description: "CPU hours per packing, chains and setup together (default: no limit)"}
  scheduling:
    type: object
    description: "how the jobs are cut; the results are the same, bit for bit"
    additionalProperties: false
    properties:
      pilots_apart_seconds:
        type: number
        minimum: 0
        default: 120
        description: "a packing's pilots are each a job of their own where together they are estimated above this many CPU seconds (hexresponse.cost); below, they run in its setup's job, which saves each a job's start-up"
  sampling:
    description: every case's sampling settings, over the defaults
    $ref: "#/$defs/settings"
    unevaluatedProperties: false
  preset: {type: [string, "null"], description: "a key of presets, merged over sampling (snakemake --config preset=paper)"}
  presets:
    type: object
    description: named blocks of sampling settings
    additionalProperties:
      $ref: "#/$defs/settings"
      unevaluatedProperties: false
  cases:
    type: array
    minItems: 1
    description: the grid; one entry per (N, p1, p2, F) point
    items: {$ref: "#/$defs/case"}
  extra_cases:
    type: array
    description: "more cases, appended to cases: what a second config file adds (config/friction.yaml), since snakemake replaces lists when it merges config files"
    items: {$ref: "#/$defs/case"}
  cluster_cases:
    type: array
    description: "more cases, appended after extra_cases: what a third config file adds (config/friction-cluster.yaml, N = 40 with friction); an entry for a case of cases or extra_cases replaces that entry's settings"
    items: {$ref: "#/$defs/case"}
  analysis:
    type: object
    required: [interior_depths, edge_depths]
    additionalProperties: false
    properties:
      interior_depths: {type: array, items: {$ref: "#/$defs/depth"}, minItems: 1, description: depths of the interior collapse (layers of every N)}
      edge_depths: {type: array, items: {$ref: "#/$defs/depth"}, minItems: 1, description: depths where h(z) is reported}
      width_check:
        type: object
        description: "optional: the P-independence check, a pressure case of width P (p1 = p2 = p) against the same N at P = 2N + 1"
        required: [N, P, p, F_over_p]
        properties:
          N: {type: integer, minimum: 1}
          P: {type: integer, minimum: 3}
          p: {type: number, exclusiveMinimum: 0}
          F_over_p: {type: number, exclusiveMinimum: 0}
        additionalProperties: false
  figures:
    type: object
    required: [fig1, fig3, fig4, fig6, fig8]
    additionalProperties: false
    properties:
      fig1:
        type: object
        description: the one packing drawn in Fig 1, sampled for one state
        required: [N, P, p1, p2, F, right_wall, sampler, sweeps, burn_in, seed]
        properties:
          N: {type: integer, minimum: 1}
          P: {type: integer, minimum: 3}
          p1: {type: number, minimum: 0}
          p2: {type: number, minimum: 0}
          F: {type: number, exclusiveMinimum: 0}
          right_wall: {type: string, enum: [rigid, piston]}
          sampler: {type: string, enum: [metropolis, hitandrun]}
          sweeps: {type: integer, minimum: 32}
          burn_in: {type: integer, minimum: 0}
          seed: {type: integer, minimum: 0}
        additionalProperties: false
      fig3:
        type: object
        description: the p2 = 0 cases of Fig 3 and the collapse, one per N
        required: [p1, F]
        properties:
          p1: {type: number, minimum: 0}
          F: {type: number, exclusiveMinimum: 0}
          right_wall: {type: string, enum: [rigid, piston]}
        additionalProperties: false
      fig4:
        type: object
        description: the pressure cases of Fig 4 (p1 = p2 = p)
        required: [p, F_over_p, profile_F_over_p, layers]
        properties:
          p: {type: number, exclusiveMinimum: 0}
          F_over_p: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 1, description: the ratios of Fig 4b}
          profile_F_over_p: {type: number, exclusiveMinimum: 0, description: the ratio of Fig 4a}
          layers: {type: array, items: {type: integer, minimum: 1}, minItems: 1, description: the depths i of Fig 4a}
          right_wall: {type: string, enum: [rigid, piston]}
        additionalProperties: false
      fig8:
        type: object
        description: the contact-force distribution P(f), one rigid-wall pressure case per ratio p1/p2 at one N
        required: [N, p2, F_over_p2, p1_over_p2]
        properties:
          N: {type: integer, minimum: 1}
          p2: {type: number, exclusiveMinimum: 0}
          F_over_p2: {type: number, exclusiveMinimum: 0}
          p1_over_p2: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 1, description: "p1/p2 >= 1/sqrt3, or the top row's end grains cannot balance"}
        additionalProperties: false
      fig9:
        type: object
        description: "optional (Fig 9 is drawn only with it): friction at one N (rigid wall), a case per mu at p2 = 0 (p1, F) and under pressure (p1 = p2 = p, F/p)"
        required: [N, mu, p2_zero, pressure]
        properties:
          N: {type: integer, minimum: 4, description: "z = 1/4, 1/2 and 3/4 must be layers: a multiple of 4"}
          mu: {type: array, items: {type: number, minimum: 0}, minItems: 2, description: friction coefficients compared (0 is the frictionless case)}
          p2_zero:
            type: object
            required: [p1, F]
            properties:
              p1: {type: number, exclusiveMinimum: 0}
              F: {type: number, exclusiveMinimum: 0}
              mu: {type: array, items: {type: number, minimum: 0}, minItems: 2, description: "this regime's own mu list (default: fig9.mu)"}
            additionalProperties: false
          pressure:
            type: object
            required: [p, F_over_p]
            properties:
              p: {type: number, exclusiveMinimum: 0}
              F_over_p: {type: number, exclusiveMinimum: 0}
            additionalProperties: false
        additionalProperties: false
      fig10:
        type: object
        description: "optional (Fig 10 and the friction width analysis run only with it): how the response widens with depth, a case per N, mu and regime (rigid wall, P = 2N + 1)"
        required: [N, mu, p2_zero, pressure]
        properties:
          N: {type: array, items: {type: integer, minimum: 4}, minItems: 1, description: "the sizes compared; with two or more, the widths' collapse at fixed z = i/N is tested"}
          mu: {type: array, items: {type: number, minimum: 0}, minItems: 1, description: friction coefficients (0 is the frictionless case)}
          limit:
            type: object
            description: "optional: the limit mu -> 0+ against mu = 0, sampled at one N in each regime (cases with this mu and with mu = 0 at that N), beside the exact centroids of a tiny packing"
            required: [N, mu]
            properties:
              N: {type: integer, minimum: 4}
              mu: {type: number, exclusiveMinimum: 0, maximum: 0.01, description: "the tiny friction coefficient that stands for the limit"}
            additionalProperties: false
          p2_zero:
            type: object
            required: [p1, F]
            properties:
              p1: {type: number, exclusiveMinimum: 0}
              F: {type: number, exclusiveMinimum: 0}
            additionalProperties: false
          pressure:
            type: object
            required: [p, F_over_p]
            properties:
              p: {type: number, exclusiveMinimum: 0}
              F_over_p: {type: number, exclusiveMinimum: 0}
            additionalProperties: false
        additionalProperties: false
      fig6:
        type: object
        description: the boundary-condition comparison, rigid against piston right wall at one N; each regime needs a case with each wall
        required: [N, p1, F_over_p1, pressure]
        properties:
          N: {type: integer, minimum: 1}
          p1: {type: number, exclusiveMinimum: 0, description: side pressure of the p2 = 0 cases}
          F_over_p1: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 1, description: "the p2 = 0 ratios (below and above sqrt3/2)"}
          pressure:
            type: object
            required: [p, F_over_p]
            properties:
              p: {type: number, exclusiveMinimum: 0}
              F_over_p: {type: number, exclusiveMinimum: 0}
            additionalProperties: false
        additionalProperties: false
