#!/bin/bash
# Run a built-in granbrown scene over every rank of a Slurm allocation (docs/cluster.md).
# Submit:            sbatch scripts/slurm_granbrown.sh
# Another scene:     SCENE=fig7 sbatch scripts/slurm_granbrown.sh
# Resume (after a time limit, a node failure or scancel): submit the same line again.
#SBATCH --job-name=granbrown
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=32
#SBATCH --cpus-per-task=1
#SBATCH --time=12:00:00
#SBATCH --output=granbrown-%j.out
set -euo pipefail

SCENE=${SCENE:-fig7-md-paper}
VENV=${VENV:-$SLURM_SUBMIT_DIR/.venv}          # made by the README's install line, on a shared disk
OUT=${OUT:-$SLURM_SUBMIT_DIR/runs/$SCENE}      # results and every unit's checkpoint: a shared disk
EXTRA=${EXTRA:-}                               # e.g. EXTRA="--set md.ranks_per_replica=2"

RESUME=""
if [ -d "$OUT" ] && [ ! -f "$OUT/results.json" ]; then
    RESUME="--resume"                          # an earlier job stopped: continue it
fi
# dsmc uses numba threads per rank: give each rank its cores (--cpus-per-task)
export NUMBA_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}

# MPICH's mpiexec (from the lammps[mpi] wheel) starts its proxies on the allocated nodes with srun
"$VENV/bin/mpiexec" -n "$SLURM_NTASKS" "$VENV/bin/granbrown" run "$SCENE" --out "$OUT" --quiet $RESUME $EXTRA
