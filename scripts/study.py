#!/usr/bin/env python
"""The studies behind docs/, as before: `python scripts/study.py NAME [options]` is
`granbrown study NAME [options]` (the studies live in granbrown/studies/).

    python scripts/study.py many-tracers --out docs/     # docs/many_tracers.md (issue 11 §4)
    python scripts/study.py beyond --out docs/           # docs/beyond_boltzmann_data.md (issue 11 §3)
    python scripts/study.py crossval --out docs/         # docs/crossval.md (issue 11 §6)
    python scripts/study.py accuracy-cost --out docs/    # docs/accuracy_cost.md (issue 11 §2)
"""
import sys

from granbrown.cli import main

if __name__ == "__main__":
    sys.exit(main(["study", *sys.argv[1:]]))
