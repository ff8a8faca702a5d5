"""The LAMMPS wheel imports and runs without LD_LIBRARY_PATH (MPICH preloaded by granbrown)."""
import os
import subprocess
import sys


def test_lammps_runs_with_granular_package_in_a_clean_environment():
    env = {k: v for k, v in os.environ.items() if k != "LD_LIBRARY_PATH"}
    code = ("from granbrown.engines.md.lammps_loader import new_lammps\n"
            "L = new_lammps()\n"
            "assert 'GRANULAR' in L.installed_packages, L.installed_packages\n"
            "L.commands_string('units lj\\ndimension 2\\natom_style sphere\\n"
            "region b block 0 10 0 10 -0.5 0.5\\ncreate_box 1 b\\n')\n"
            "print(L.version())\n")
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert int(proc.stdout.strip()) >= 20240829
