"""The configuration: every constant of docs/model.md, its unit, its check, and the presets.

A `Config` is a frozen dataclass of frozen section dataclasses (picklable, hashable), built by
`load_config`. The package: `values` (each value's check), `sections` (the sections, docs/model.md),
`checks` (the checks that involve more than one value), `resolve` (`Config` and how values are applied),
`presets`, `io` (reading and writing); the gene tables are `cpgwalk.spec.genes`'s.
"""

from ..spec.genes import (
    BALANCE_LAYOUTS,
    BODY_FIELDS,
    BODY_GENES,
    DEFAULT_TEMPLATE,
    GENE_LAYOUTS,
    NEURONS,
    WEIGHT_NAMES,
    Gene,
)
from .checks import (
    MAX_CELLS,
    MAX_STEPS_PER_EVALUATION,
    check_battery,
    check_stages,
    max_touchdowns,
)
from .conditions import check_conditions, check_scorable
from .io import STORED_SECTIONS, config_from_dict, config_to_dict, config_to_toml, load_config, parse_override
from .presets import PRESETS
from .repertoire import (
    Repertoire,
    check_repertoire,
    read_repertoire,
    resolve_paths,
    switching_refused,
    write_repertoire,
)
from .resolve import Config
from .sections import (
    BATTERY_PUSH_PHASES,
    ONE_PUSH,
    SECTIONS,
    VARIED,
    VARY_PLACES,
    Body,
    Cpg,
    Evaluation,
    Ga,
    Genome,
    Ground,
    Incremental,
    Objective,
    Qd,
    Start,
    Terrain,
    Vary,
)
from .values import VARY_DT_MAX

__all__ = ["BALANCE_LAYOUTS", "BATTERY_PUSH_PHASES", "BODY_FIELDS", "BODY_GENES", "Body", "Config", "Cpg",
           "DEFAULT_TEMPLATE", "Evaluation", "GENE_LAYOUTS", "Ga", "Gene", "Genome", "Ground", "Incremental",
           "MAX_CELLS", "MAX_STEPS_PER_EVALUATION", "NEURONS", "ONE_PUSH", "Objective", "PRESETS", "Qd", "Repertoire",
           "SECTIONS", "STORED_SECTIONS", "Start", "Terrain", "VARIED", "VARY_DT_MAX", "VARY_PLACES", "Vary",
           "WEIGHT_NAMES",
           "check_battery", "check_conditions", "check_repertoire", "check_scorable", "check_stages",
           "config_from_dict", "config_to_dict", "config_to_toml", "load_config",
           "max_touchdowns", "parse_override", "read_repertoire", "resolve_paths", "switching_refused",
           "write_repertoire"]
