"""The generated layout modules are current, and the tables they come from are consistent."""

from __future__ import annotations

import numpy as np

from cueing import gen_slots, tables
from cueing import layout as L
from cueing.plant import layout as PL


def test_generated_modules_match_the_tables():
    for path, text in gen_slots.targets().items():
        assert path.read_text() == text, f"{path.name} is stale: run python -m cueing.gen_slots"


def test_workspace_regions_tile_the_block_without_overlap():
    # every slot and element, core and plant, at its own offset; together they fill the block exactly
    offsets = []
    for off in (L.P, L.S, L.U, L.O, L.T, L.M):
        region = next(r for r in tables.CORE_REGIONS if r.kind == type(off).__name__)
        for name, size, _ in region.slots:
            offsets += [getattr(off, name) + k * L.LANES for k in range(size)]
    for base, region in zip((PL.WP, PL.WS, PL.WY, PL.WT), tables.PLANT_REGIONS):
        offsets += [base + (region.row[name] + k) * L.LANES for name, size, _ in region.slots for k in range(size)]
    assert sorted(offsets) == list(range(0, L.BLOCK_LEN, L.LANES))


def test_named_elements_are_the_sized_slots_elements():
    assert [L.S.good_ax_fps2, L.S.good_accel_meas_v] == [L.S.good, L.S.good + (L.N_INPUTS - 1) * L.LANES]
    assert L.S.cmd_deg_yaw == L.S.cmd_deg + 2 * L.LANES
    assert L.P_U_JUMP_QBAR_PSF == L.P_U_JUMP + L.U_QBAR_PSF


def test_wiring_connects_signals_of_the_same_unit():
    for src, dst in tables.SENSOR_WIRING:
        assert src in tables.PLANT_OUTPUTS.names and dst in tables.FEEDBACK_INPUTS
        assert src.rsplit("_", 1)[1] == dst.rsplit("_", 1)[1]
    assert {d for _, d in tables.SENSOR_WIRING} == set(tables.FEEDBACK_INPUTS)  # every plant-fed input wired once
    assert sorted(d for _, d in tables.COMMAND_WIRING) == sorted(tables.PLANT_INPUTS)
    at = dict((d, s) for s, d in tables.COMMAND_WIRING)
    assert L.COMMAND_WIRING_AT == tuple(getattr(L.O, at[name]) for name in tables.PLANT_INPUTS)


def test_enum_codes_are_what_the_kernels_compare_with():
    from cueing.config import CueingConfig, TiltConfig
    from cueing.params import compile_params
    from cueing.plant import PlantConfig, build_plant

    for mode, code in (("output", L.TILT_MODE_OUTPUT), ("command", L.TILT_MODE_COMMAND), ("off", L.TILT_MODE_OFF)):
        p = compile_params(CueingConfig(tilt=TiltConfig(mode=mode)), 1 / 60)
        assert p[L.P_TILT_MODE] == code
    models = (("rigid-beam", PL.MODEL_RIGID_BEAM), ("identified", PL.MODEL_IDENTIFIED), ("lti", PL.MODEL_LTI))
    for model, code in models:
        assert build_plant(PlantConfig(model=model), 1 / 60).params[PL.P_MODEL] == code


def test_washout_coefficients_by_name_give_the_designed_filter():
    # order 3 at 60 Hz: the two sections' named coefficients, cascaded, are the bilinear transform's
    from scipy import signal

    from cueing.params import washout_sos

    c = washout_sos(3, 2.0, 0.7, 0.4, 1 / 60)
    bq = np.array([c[L.SOS_BQ_B0], c[L.SOS_BQ_B1], c[L.SOS_BQ_B2]]), np.array([1.0, c[L.SOS_BQ_A1], c[L.SOS_BQ_A2]])
    fo = np.array([c[L.SOS_FO_B0], c[L.SOS_FO_B1]]), np.array([1.0, c[L.SOS_FO_A1]])
    w = 0.5
    b, a = signal.bilinear([1.0, 0.0, 0.0, 0.0], np.polymul([1.0, 2 * 0.7 * w, w * w], [1.0, 0.4]), fs=60.0)
    z = np.exp(1j * np.linspace(0.01, 3.0, 7))
    h = np.polyval(b, z) / np.polyval(a, z)
    h_sos = (np.polyval(bq[0], z) / np.polyval(bq[1], z)) * (np.polyval(fo[0], z) / np.polyval(fo[1], z))
    assert np.allclose(h_sos, h, rtol=1e-9)
