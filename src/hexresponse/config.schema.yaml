$schema: "https://json-schema.org/draft/2020-12/schema"
description: hexresponse configuration (checked by snakemake.utils.validate; physics checks follow in hexresponse.pipeline)
type: object
required: [sampling, cases, analysis, figures]
properties:
  results_dir: {type: string, description: where every output goes (default results)}
  sampling:
    type: object
    description: defaults for every case; a case may override any of them
    required: [sampler, chains, sweeps, burn_in, batches, seed]
    properties:
      sampler: {type: string, enum: [auto, metropolis, hitandrun]}
      chains: {type: integer, minimum: 2}
      sweeps: {type: integer, minimum: 32}
      burn_in: {type: integer, minimum: 0}
      batches: {type: integer, minimum: 32}
      seed: {type: integer, minimum: 0}
      target_abs_err: {type: [number, "null"], exclusiveMinimum: 0, description: "standard error wanted on every G; chains are planned from the pilot"}
      target_rel_err: {type: [number, "null"], exclusiveMinimum: 0, description: "relative error wanted on the collapse values (p2 = 0)"}
      max_sweeps: {type: integer, minimum: 32, description: "cap on the planned sweeps per chain"}
    additionalProperties: false
  preset: {type: [string, "null"], description: "a key of presets, merged over sampling (snakemake --config preset=paper)"}
  presets:
    type: object
    additionalProperties:
      type: object
      properties:
        target_abs_err: {type: [number, "null"], exclusiveMinimum: 0, description: "standard error wanted on every G; chains are planned from the pilot"}
        target_rel_err: {type: [number, "null"], exclusiveMinimum: 0, description: "relative error wanted on the collapse values (p2 = 0)"}
        max_sweeps: {type: integer, minimum: 32, description: "cap on the planned sweeps per chain"}
        sweeps: {type: integer, minimum: 32}
        burn_in: {type: integer, minimum: 0}
        chains: {type: integer, minimum: 2}
      additionalProperties: false
  cases:
    type: array
    minItems: 1
    items:
      type: object
      required: [N, p1, p2, F]
      properties:
        N: {type: integer, minimum: 1}
        P: {type: integer, minimum: 3}
        p1: {type: number, minimum: 0}
        p2: {type: number, minimum: 0}
        F: {type: number, exclusiveMinimum: 0}
        right_wall: {type: string, enum: [rigid, piston]}
        sampler: {type: string, enum: [auto, metropolis, hitandrun]}
        chains: {type: integer, minimum: 2}
        sweeps: {type: integer, minimum: 32}
        burn_in: {type: integer, minimum: 0}
        batches: {type: integer, minimum: 32}
        seed: {type: integer, minimum: 0}
        target_abs_err: {type: [number, "null"], exclusiveMinimum: 0, description: "standard error wanted on every G; chains are planned from the pilot"}
        target_rel_err: {type: [number, "null"], exclusiveMinimum: 0, description: "relative error wanted on the collapse values (p2 = 0)"}
        max_sweeps: {type: integer, minimum: 32, description: "cap on the planned sweeps per chain"}
      additionalProperties: false
  analysis:
    type: object
    required: [interior_depths, edge_depths]
    properties:
      interior_depths: {type: array, items: {type: number, exclusiveMinimum: 0, maximum: 1}, minItems: 1}
      edge_depths: {type: array, items: {type: number, exclusiveMinimum: 0, maximum: 1}, minItems: 1}
  figures:
    type: object
    required: [fig1, fig3, fig4]
    properties:
      fig1:
        type: object
        required: [N, P, p1, p2, F, right_wall, sampler, sweeps, burn_in, seed]
      fig3:
        type: object
        required: [p1, F]
      fig4:
        type: object
        required: [p, F_over_p, profile_F_over_p, layers]
