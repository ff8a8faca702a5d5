"""CI: the wheel holds every file the package folders track (modules and package data: scenes,
calibration defaults, LAMMPS inputs), the licence, and the version the source says.

    python .ci/check_wheel.py DIST/granbrown-*.whl     (from the top of a git checkout)
"""
import re
import subprocess
import sys
import zipfile
from pathlib import Path

PACKAGES = ("granbrown", "analysis", "lammps_inputs")


def main(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    tracked = subprocess.run(["git", "ls-files", *PACKAGES], capture_output=True, text=True,
                             check=True).stdout.split()
    missing = [f for f in tracked if f not in names]
    version = re.search(r'^__version__ = "([^"]+)"', Path("granbrown/__init__.py").read_text(), re.M).group(1)
    info = f"granbrown-{version}.dist-info"
    missing += [f"{info}/{f}" for f in ("METADATA", "licenses/LICENSE") if f"{info}/{f}" not in names]
    if missing:
        sys.exit(f"{wheel}: {len(missing)} file(s) of the source missing from the wheel: {', '.join(missing)} "
                 "(declare package data in pyproject.toml [tool.setuptools.package-data])")
    print(f"{Path(wheel).name}: all {len(tracked)} tracked files of {', '.join(PACKAGES)}, METADATA and LICENSE")


if __name__ == "__main__":
    main(sys.argv[1])
