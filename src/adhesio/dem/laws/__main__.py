"""``python -m adhesio.dem.laws``: the law registry (id, name, module) or, with
``--show-dispatch``, the source of the dispatch generated from it (the functions the contact
pass calls; each branch calls a law's function under the law's name)."""
from __future__ import annotations

import argparse
import sys

from . import REGISTRY, dispatch_source


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m adhesio.dem.laws", description=__doc__.splitlines()[0])
    p.add_argument("--show-dispatch", action="store_true",
                   help="print the generated dispatch (law_step, law_energy, law_prepare, law_release)")
    args = p.parse_args(argv)
    if args.show_dispatch:
        print(dispatch_source(), end="")
    else:
        for law in REGISTRY:
            print(f"{law.id} {law.name} ({law.__module__}.{law.__qualname__})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
