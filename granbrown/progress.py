"""Progress bars for long work (tqdm), or a silent stand-in when disabled or not MPI rank 0."""
from tqdm import tqdm

from .parallel import is_root


class _NoBar:
    def update(self, n=1): pass
    def set_postfix(self, **kw): pass
    def close(self): pass


def progress(enabled, total, desc, unit, initial=0):
    if not enabled or not is_root():
        return _NoBar()
    return tqdm(total=total, initial=initial, desc=desc, unit=unit, dynamic_ncols=True)
