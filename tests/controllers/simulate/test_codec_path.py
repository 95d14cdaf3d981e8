"""The offline simulator passes the bus messages as objects; a session over the bus encodes and decodes each
one. Both paths must give the same session bit for bit — every recorded column, the ground truth, the
events and the supervisor's counts — for each law on its device, also with command latency and a forced
mode, because a run without the codec is only worth its speed if it is the session the bus would run."""

import numpy as np
import pytest

from controllers.simulate import run

CASES = [
    ("tpi", "pvsed", {}),
    ("tpi", "pvsed", {"delay_periods": 1, "mode": "robot_in_charge"}),
    ("stiffness_mapping", "end_effector", {}),
    ("prescribed_performance", "cable_arm", {"delay_periods": 2}),
]


@pytest.mark.parametrize("controller,device,options", CASES,
                         ids=[f"{c}-{d}-{'-'.join(o) or 'plain'}" for c, d, o in CASES])
def test_objects_and_codec_give_the_same_session(controller, device, options):
    direct = run(controller, device, seconds=1.5, **options)
    coded = run(controller, device, seconds=1.5, through_codec=True, **options)
    assert direct.fault == coded.fault == ""
    assert len(direct.t) > 500
    np.testing.assert_array_equal(direct.t, coded.t)
    assert sorted(direct.series) == sorted(coded.series)
    for name, values in direct.series.items():
        np.testing.assert_array_equal(values, coded.series[name], err_msg=name)
    for name, values in direct.truth.items():
        np.testing.assert_array_equal(values, coded.truth[name], err_msg=name)
    assert [(e.kind, e.t, e.data) for e in direct.events] == [(e.kind, e.t, e.data) for e in coded.events]
    assert direct.supervision == coded.supervision
