"""What the command lines share (``adhesio`` and its lazy commands, e.g. ``adhesio test``): the
negative values of options, a material from ``--material``/``--set``/``--table`` with its
refusals named by the option, a ParameterError's hint.  It imports no command's module, so
that a command's module and :mod:`adhesio.cli` (which hands lazy commands over by name) do
not import each other."""
from __future__ import annotations

from .errors import ParameterError


def material_of(spec, overrides=(), table=None):
    """:func:`adhesio.units.resolve_material`, its refusal of an override naming ``--set KEY``
    and the value as typed, and of the material file or its table naming ``--material`` or
    ``--table``."""
    from .units import canonical_key, resolve_material

    try:
        return resolve_material(spec, overrides, table)
    except ParameterError as exc:
        typed = {canonical_key(o.partition("=")[0]): o.partition("=")[2] for o in overrides if "=" in o}
        if exc.name in typed:
            raise ParameterError(f"--set {exc.name}", typed[exc.name], exc.valid,
                                 _hint_of(exc)) from None
        if exc.name in ("material", "table"):   # the file or table itself: its option
            raise ParameterError(f"--{exc.name}", exc.value, exc.valid, _hint_of(exc)) from None
        raise


def _hint_of(exc) -> str:
    """The hint of a ParameterError's message (what follows the valid range, unbracketed)."""
    msg, head = str(exc), f"valid range is {exc.valid}"
    rest = msg[msg.find(head) + len(head):].strip() if head in msg else ""
    return rest[1:-1] if rest.startswith("(") and rest.endswith(")") else rest


_VALUE_OPTIONS = ("--fn", "--fn-range", "--stress-range", "--set")


def join_negative_values(argv, options=_VALUE_OPTIONS):
    """``--fn -2nN`` -> ``--fn=-2nN`` for the ``options`` whose value may be negative (argparse
    would take ``-2nN`` for an option); ``adhesio test`` uses it with its own options."""
    out, i = [], 0
    while i < len(argv):
        a = argv[i]
        if a in options and i + 1 < len(argv) and argv[i + 1][:2] in {f"-{d}" for d in "0123456789."}:
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out




#: the ``--wall-adhesion`` choices (= :data:`adhesio.powder.wall.WALL_ADHESIONS`, which the
#: dataclasses check again; a literal here so that a parser imports no engine module)
WALL_ADHESION_CHOICES = ("same", "none")


def add_wall_contact_options(parser, walls: str, contact: str, note: str = "") -> None:
    """``--wall-friction MU`` and ``--wall-adhesion {same,none}`` of a powder test whose walls
    are ``walls`` (e.g. "the wall", "the drum's walls") and whose friction option sets the
    particles' contact with ``contact`` (e.g. "the wall", "the shell"); ``note`` ends the
    adhesion's help."""
    parser.add_argument("--wall-friction", type=float, default=None, metavar="MU",
                        help=f"friction coefficient of the particles' contact with {contact} [-] "
                             "(default: the particles' own, mu or the Tomas law's mu_i)")
    parser.add_argument("--wall-adhesion", choices=WALL_ADHESION_CHOICES, default="same",
                        help=f"same: the particles' law's adhesion against {walls}; none: "
                             f"{walls} the particles do not stick to (no adhesion, for the Tomas "
                             "law no F_H0 and no load-dependent adhesion)" + note)


__all__ = ["WALL_ADHESION_CHOICES", "add_wall_contact_options", "join_negative_values", "material_of"]
