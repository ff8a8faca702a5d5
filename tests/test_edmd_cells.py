"""The cell slots of the edmd engine: a scan reads each cell's slots rounded up to cells.PAD,
so every slot past a cell's count must hold a NaN position, through crossings and regrowth."""
import numpy as np

from granbrown.engines.edmd import cells, kernel as K, replica as R
from granbrown.engines.edmd.throughput import gas_setup


def _empty_slots_are_nan(S):
    F, count = S[K.S_F], S[7]
    assert F.shape[2] % cells.PAD == 0
    for c in range(F.shape[0]):
        assert not np.isnan(F[c, 0, :count[c]]).any()
        assert np.isnan(F[c, 0, count[c]:]).all()


def test_slots_past_a_cells_count_hold_nan_after_crossings_and_growth():
    su, nu = gas_setup(400, 0.1, 2.0)
    S, g, c, prm, ip = R.new_gas(su, 3)
    _empty_slots_are_nan(S)
    R.advance_to(S, g, c, prm, ip, 20.0 / nu, su, "test")
    assert c[K.C_CROSSINGS] > 1000
    _empty_slots_are_nan(S)
    K.room(S, S[K.S_F].shape[2] + 1)                # regrown: the new slots are empty too
    _empty_slots_are_nan(S)
    R.advance_to(S, g, c, prm, ip, 40.0 / nu, su, "test")
    _empty_slots_are_nan(S)
