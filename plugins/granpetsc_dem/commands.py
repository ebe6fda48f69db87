"""Commands the DEM plugin adds to ``granpetsc`` (entry-point group ``granpetsc.commands``).

A command object has ``help`` and ``description`` (strings), ``add_arguments(parser)`` and
``run(args, echo) -> exit code``, ``echo`` printing on rank 0 (:mod:`granpetsc.cli`).
"""

from __future__ import annotations

import json
import math

from granpetsc.errors import InputError


class RestitutionCommand:
    """``granpetsc dem-restitution SCENE --contact C --speed V``: one head-on collision with the
    DEM kernel and the scene's ``dem`` settings (Eq. 5.1, Table 5-2 defaults)."""

    help = "restitution and contact time of one DEM collision"
    description = ("Simulate one head-on collision with the DEM kernel and the scene's dem settings "
                   "(Eq. 5.1, Table 5-2 defaults); print the coefficient of restitution and the "
                   "contact duration.")

    @staticmethod
    def add_arguments(parser):
        from granpetsc.cli import add_set_option

        parser.add_argument("scene", metavar="SCENE.yaml",
                            help="scene file (grains and the dem section)")
        parser.add_argument("--contact", required=True,
                            choices=("grain-grain", "grain-wall", "grain-base", "grain-lid"))
        parser.add_argument("--speed", required=True, type=float, metavar="V",
                            help="normal approach speed in m/s (grain-grain: the pair's relative "
                            "speed)")
        parser.add_argument("--json", action="store_true", help="print the result as JSON")
        add_set_option(parser)

    @staticmethod
    def run(args, echo) -> int:
        from granpetsc.config import load_scene

        from .collision import collide_scene

        scene = load_scene(args.scene, args.set)
        if not (args.speed > 0 and math.isfinite(args.speed)):
            raise InputError(f"--speed must be a positive, finite speed in m/s, got {args.speed!r}.")
        result = collide_scene(scene, args.contact, args.speed)
        if args.json:
            echo(json.dumps(result, indent=2))
        else:
            echo(f"{result['contact']} at {result['speed_m_s']:g} m/s: e = {result['e']:.6f}, "
                 f"contact time {result['contact_time_s'] * 1e6:.4f} us ({result['steps']} steps "
                 f"of {result['dt_s']:g} s, max overlap {result['max_overlap_m'] * 1e6:.3f} um)")
        return 0
