"""Write the bundled wall layouts, ``fmus/sensors/layouts`` (run from the repository root):

    ./venv-run python examples/make_wall_layouts.py

Each layout is a passage of constant width around a midline made of straight runs and
circular bends (:func:`simuun.passages.passage`). The
files written are the ones committed here: corridor.json, bend.json (and bend.txt, the
same layout in the two-column text form), maze.json.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from simuun.passages import passage  # noqa: E402
from fmus.sensors.walls import LAYOUTS, write_text  # noqa: E402


def main() -> None:
    layouts = {
        "corridor": passage("straight corridor, 0.6 m wide", [("straight", 30.0, 0.0)], 0.6),
        "bend": passage("corridor with a 60 degree bend to the left of radius 12 m, 0.6 m wide",
                        [("straight", 3.0, 0.0), ("turn", 12.0, 60.0), ("straight", 3.0, 0.0)], 0.6),
        # Bends are as tight as the report's gain k = 0.029 lets our CPG swimmer follow
        # without touching: it turns at about 27 deg/s per unit of k S (I_R - I_L = 2 k S),
        # so a bend of radius R at 0.3 m/s needs S = 0.3 / (R 0.47 k) (1/m), read only
        # within about 0.1 m of the outer wall when R = 12 m.
        "maze": passage("maze: a winding passage, bends of 45, -90 and 45 degrees of radius 12 m, "
                        "0.6 m wide (like Fig. 15)",
                        [("straight", 2.5, 0.0), ("turn", 12.0, 45.0), ("straight", 4.0, 0.0),
                         ("turn", 12.0, -90.0), ("straight", 4.0, 0.0), ("turn", 12.0, 45.0),
                         ("straight", 4.0, 0.0)], 0.6),
    }
    for name, layout in layouts.items():
        (LAYOUTS / f"{name}.json").write_text(layout.to_json(pretty=True) + "\n")
        print(f"{name}.json: {len(layout.segments)} wall segments")
    write_text(layouts["bend"], LAYOUTS / "bend.txt")
    print("bend.txt")


if __name__ == "__main__":
    main()
