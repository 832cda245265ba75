"""Write the parameter tables of the package READMEs from the nodes' schemas.

Each README holds, between `<!-- parameters: NODE -->` and `<!-- /parameters -->`, exactly
`core_pkg.schema.markdown_table(Schema)` (the packages' tests check it). After changing a
schema, run (in a sourced workspace): `python tools/param_tables.py`.
"""
from __future__ import annotations

import sys
from pathlib import Path

from mpc_pkg.nmpc_params import NmpcParameters
from planner_pkg.lifecycle_params import LifecycleManagerParameters
from planner_pkg.planner_params import PlannerParameters
from sim_pkg.bag.params import PlayParameters, RecordParameters
from core_pkg.schema import markdown_table, table_pattern
from sim_pkg.sim.sim_params import SimParameters

REPO = Path(__file__).resolve().parent.parent
TABLES = {
    'sim_pkg/README.md': {'quadrotor_sim': SimParameters, 'bag_record': RecordParameters,
                          'bag_play': PlayParameters},
    'planner_pkg/README.md': {'hlt_planner': PlannerParameters,
                              'lifecycle_manager': LifecycleManagerParameters},
    'mpc_pkg/README.md': {'nmpc_controller': NmpcParameters},
}


def main() -> int:
    for readme, nodes in TABLES.items():
        path = REPO / readme
        text = path.read_text()
        for node, schema in nodes.items():
            pattern = table_pattern(node)
            if not pattern.search(text):
                print(f'{readme}: no markers for {node}', file=sys.stderr)
                return 1
            text = pattern.sub(lambda m: m.group(1) + markdown_table(schema) + m.group(3), text)
        path.write_text(text)
        print(f'{readme}: {", ".join(nodes)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
