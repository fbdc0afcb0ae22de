"""``adhesio design hopper``: Jenike's mass-flow hopper for a shear study's flow function.

    adhesio design hopper STUDY_DIR (--wall-friction-angle 20deg | --wall-study WALL_DIR)
                          [--geometry conical|plane] [--half-angle 15deg] [--variant NAME]
                          [--margin 3deg] [--samples 2000] [--seed 0] [--json]

Reads ``STUDY_DIR/summary.json`` (``adhesio study``) and the wall friction angle, given or from
a wall friction test's folder (``adhesio test wall``: its ``phi_x_design``,
:func:`adhesio.design.hopper.read_wall_study`), prints per variant the mass-flow limit,
the chosen half-angle, the flow factor, sigma_1,crit, sigma_c,crit and the critical outlet B_c
with its 95 % interval (:mod:`adhesio.design.hopper`).  Units only here (angles need a unit:
``20deg``, ``0.35rad``); a bad option is one line naming it, its value and the valid range,
exit code 2.
"""
from __future__ import annotations

import json
import math
import sys

from .._argparse import EXIT_USAGE, Parser, UsageError
from ..errors import AdhesioError, ParameterError
from . import hopper as Hp
from . import jenike as J


def _parser() -> Parser:
    p = Parser(prog="adhesio design", see_help=True,
               description="Silo and hopper design from adhesio's own flow functions.")
    sub = p.add_subparsers(dest="what")
    q = sub.add_parser("hopper", help="Jenike's mass-flow hopper: mass-flow limit, flow factor, "
                                      "critical outlet with its interval",
                       description="Jenike's method (radial stress field, flow factor, critical "
                                   "outlet B_c = H sigma_c,crit / (rho_b g)) for the flow function, "
                                   "phi_e and bulk density of a shear study (docs/design.md).")
    q.add_argument("study", metavar="STUDY_DIR", help="a folder written by adhesio study")
    wall = q.add_mutually_exclusive_group(required=True)
    wall.add_argument("--wall-friction-angle", metavar="ANGLE",
                      help="the wall friction angle phi_x of the hopper wall, with unit (20deg)")
    wall.add_argument("--wall-study", metavar="WALL_DIR",
                      help="phi_x from a wall friction test: a folder written by adhesio test wall "
                           "(or its results.json); the largest angle of its valid points")
    q.add_argument("--geometry", choices=sorted(J.GEOMETRIES), default="conical",
                   help="conical (circular outlet, B_c its diameter) or plane (wedge, B_c the "
                        "slot width); default conical")
    q.add_argument("--half-angle", default=None, metavar="ANGLE",
                   help="the hopper's half-angle from the vertical (default: conical, the "
                        "mass-flow limit minus --margin; plane, the half-angle of the smallest ff)")
    q.add_argument("--margin", default="3deg", metavar="ANGLE",
                   help="the default half-angle's margin below the conical mass-flow limit (3deg)")
    q.add_argument("--variant", default=None, help="one variant of the study (default: all)")
    q.add_argument("--samples", default=str(Hp.SAMPLES),
                   help=f"Monte Carlo samples of the interval (default {Hp.SAMPLES}; 0: none)")
    q.add_argument("--seed", default=str(Hp.SEED), help="seed of the samples (default 0)")
    q.add_argument("--json", action="store_true", help="the results as JSON (SI, angles in deg)")
    return p


def _angle(option: str, text: str, lo_deg: float, hi_deg: float, hi_open: bool = True) -> float:
    from ..units import parse_quantity

    v = parse_quantity(option, text, "radian", require_unit=True)
    top = v < math.radians(hi_deg) if hi_open else v <= math.radians(hi_deg)
    if not (math.radians(lo_deg) <= v and top):
        raise ParameterError(option, text, f"[{lo_deg:g}deg, {hi_deg:.4g}deg{')' if hi_open else ']'}")
    return v


def _int(option: str, text: str, lo: int, hi: int) -> int:
    try:
        v = int(text)
    except ValueError:
        raise ParameterError(option, text, f"an integer in [{lo}, {hi}]") from None
    if not lo <= v <= hi:
        raise ParameterError(option, text, f"an integer in [{lo}, {hi}]")
    return v


def _deg(v):
    return None if v is None or not math.isfinite(v) else math.degrees(v)


def run(args) -> list[dict]:
    """The designs of the study's variants (SI, angles in rad), each with its ``variant``."""
    if args.wall_study is not None:
        wall = Hp.read_wall_study(args.wall_study)
        phi_x = wall["phi_x"]
        given = f"{math.degrees(phi_x):.4g}deg"
        option = "--wall-study"
        if not 0.0 <= phi_x < math.radians(80.0):
            raise ParameterError(option, args.wall_study, "a wall test whose phi_x is in [0deg, 80deg)",
                                 f"its phi_x is {given}")
    else:
        wall = None
        phi_x = _angle("--wall-friction-angle", args.wall_friction_angle, 0.0, 80.0)
        given, option = args.wall_friction_angle, "--wall-friction-angle"
    margin = _angle("--margin", args.margin, 0.0, 30.0, hi_open=False)
    samples = _int("--samples", args.samples, 0, 1_000_000)
    seed = _int("--seed", args.seed, 0, 2**32 - 1)
    theta = (_angle("--half-angle", args.half_angle, 0.5, 89.0)
             if args.half_angle is not None else None)
    study = Hp.read_study(args.study)
    if args.variant is not None and args.variant not in study:
        raise ParameterError("--variant", args.variant, " | ".join(study) or "(the study has none)")
    names = [args.variant] if args.variant is not None else list(study)
    out = []
    for name in names:
        levels = study[name]
        Hp._check_levels(levels, f"{args.study} (variant {name})")
        phi_e_mean = sum(lv.phi_e for lv in levels) / len(levels)
        if phi_x >= phi_e_mean:
            raise ParameterError(option, given if wall is None else args.wall_study,
                                 f"[0deg, phi_e = {math.degrees(phi_e_mean):.4g}deg) for variant {name}",
                                 "a wall rougher than the solid's internal friction: no mass flow")
        if theta is not None and args.geometry == "conical":
            lim = J.mass_flow_limit(phi_e_mean, phi_x, "conical")
            if theta > lim:
                raise ParameterError("--half-angle", args.half_angle,
                                     f"[0.5deg, {math.degrees(lim):.4g}deg], the conical mass-flow "
                                     f"limit of variant {name} (phi_e = "
                                     f"{math.degrees(phi_e_mean):.4g} deg, phi_x = "
                                     f"{math.degrees(phi_x):.4g} deg)")
        if theta is None and args.geometry == "plane" and \
                J.mass_flow_bound(phi_e_mean, phi_x, "plane") <= math.radians(1.0):
            raise ParameterError("--half-angle", "(not given)", "a given half-angle for this wedge",
                                 f"variant {name} (phi_e = {math.degrees(phi_e_mean):.4g} deg, "
                                 f"phi_x = {math.degrees(phi_x):.4g} deg) has no conservative "
                                 "mass-flow bound: even a cone has no radial field")
        try:
            d = Hp.design(levels, phi_x, args.geometry, theta, margin, samples, seed,
                          where=f"{args.study} (variant {name})")
        except ParameterError as exc:
            if exc.name != "phi_x":
                raise
            # the radial stress field's refusal (in rad): named by the option, in degrees
            raise ParameterError(option, given if wall is None else args.wall_study,
                                 f"a wall friction angle with a conical radial stress field for "
                                 f"variant {name} (phi_e = {math.degrees(phi_e_mean):.4g}deg)",
                                 f"at phi_x = {math.degrees(phi_x):.4g}deg none exists: no mass "
                                 "flow at any half-angle") from None
        d["phi_x_source"] = ({"wall_study": wall["source"], "sigma_w": wall["sigma_w"],
                              "valid_points": wall["valid_points"]} if wall is not None
                             else {"given": args.wall_friction_angle})
        out.append(dict(d, variant=name))
    return out


def as_json(designs: list[dict]) -> dict:
    """The designs for ``--json``: SI units, angles in degrees (``units`` says which)."""
    ang = ("phi_x", "phi_e", "mass_flow_limit", "mass_flow_bound", "theta", "margin")
    rows = []
    for d in designs:
        r = {k: (_deg(v) if k in ang else v) for k, v in d.items() if k != "levels"}
        r["levels"] = [dict(lv, phi_e=_deg(lv["phi_e"]), phi_e_std=_deg(lv["phi_e_std"]))
                       for lv in d["levels"]]
        rows.append(r)
    units = {"phi_x": "deg", "phi_e": "deg", "mass_flow_limit": "deg", "mass_flow_bound": "deg",
             "theta": "deg",
             "margin": "deg", "sigma_1_crit": "Pa", "sigma_c_crit": "Pa", "rho_b": "kg/m^3",
             "B_c": "m", "ff": "1", "H": "1", "flow_function.a": "1", "flow_function.b": "Pa"}
    return {"units": units, "designs": _clean(rows)}


def _clean(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None if math.isnan(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    return v


def _fmt_len(v):
    if not math.isfinite(v):
        return "none (the flow function stays above sigma_1/ff: an arch at every outlet)"
    return f"{v * 1e3:.4g} mm"


def format_design(d: dict) -> str:
    """The lines ``adhesio design hopper`` prints for one variant."""
    geo = d["geometry"]
    lim = d["mass_flow_limit"]
    lines = [f"{d['variant']}: {geo} hopper, phi_x = {math.degrees(d['phi_x']):.3g} deg, "
             f"phi_e = {math.degrees(d['phi_e']):.3g} deg (at sigma_1,crit), "
             f"flow function sigma_c = {d['flow_function']['a']:.3g} sigma_1 + "
             f"{d['flow_function']['b'] / 1e3:.3g} kPa ({d['flow_function']['levels']} levels)"]
    src = d.get("phi_x_source") or {}
    if "wall_study" in src:
        sw = src.get("sigma_w")
        at = f" at sigma_w = {sw / 1e3:.3g} kPa" if isinstance(sw, (int, float)) else ""
        lines.append(f"  phi_x from the wall test {src['wall_study']}: the largest of its "
                     f"{src.get('valid_points')} valid points{at}")
    if math.isfinite(lim):
        lines.append(f"  mass-flow limit: {math.degrees(lim):.2f} deg")
    else:
        lines.append("  mass-flow limit: none from the radial stress field (plane flow: it exists at "
                     f"every half-angle); conservative bound {math.degrees(d['mass_flow_bound']):.2f} "
                     "deg (the conical limit)")
    how = ("given" if d["theta_given"] else
           (f"limit - {math.degrees(d['margin']):.3g} deg" if geo == "conical"
            else "smallest ff within the bound"))
    lines.append(f"  half-angle: {math.degrees(d['theta']):.2f} deg ({how}); H = {d['H']:.3f}; "
                 f"ff = {d['ff']:.3f}")
    if geo == "plane" and d.get("beyond_bound"):
        lines.append("  the half-angle is beyond the conservative bound: the mass flow of this wedge "
                     "rests on a plane-flow boundary (Jenike's charts), which is not reproduced here")
    iv = d.get("interval")

    def rng(key, scale, fmt):
        if not iv or not iv.get(key):
            return ""
        lo, _, hi = iv[key]
        return f" [{lo * scale:{fmt}}, {hi * scale:{fmt}}]"
    if math.isfinite(d["sigma_1_crit"]):
        lines.append(f"  sigma_1,crit = {d['sigma_1_crit'] / 1e3:.4g} kPa{rng('sigma_1_crit', 1e-3, '.4g')}, "
                     f"sigma_c,crit = {d['sigma_c_crit'] / 1e3:.4g} kPa{rng('sigma_c_crit', 1e-3, '.4g')}, "
                     f"rho_b = {d['rho_b']:.4g} kg/m3"
                     + ("  (extrapolated beyond the measured sigma_1)" if d["extrapolated"] else ""))
    what = "diameter" if geo == "conical" else "slot width"
    lines.append(f"  critical outlet B_c ({what}) = {_fmt_len(d['B_c'])}"
                 + (f", 95 % interval{rng('B_c', 1e3, '.4g')} mm" if iv and iv.get("B_c") else ""))
    if iv:
        lines.append(f"  interval: {iv['used']} of {iv['samples']} samples (seed {iv['seed']}); "
                     f"{iv['no_mass_flow']} beyond the mass-flow limit, {iv['no_intersection']} "
                     f"without a critical point, {iv['degenerate']} degenerate")
    return "\n".join(lines)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = _parser().parse_args(argv)
        if args.what is None:
            _parser().print_help()
            return EXIT_USAGE
        designs = run(args)
        if args.json:
            print(json.dumps(as_json(designs), indent=1))
        else:
            print("\n".join(format_design(d) for d in designs))
        return 0
    except UsageError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_USAGE
    except AdhesioError as exc:
        print(f"adhesio design: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
