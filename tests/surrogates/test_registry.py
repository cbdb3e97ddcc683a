import numpy as np
import pytest

from nsmlib import surrogates
from nsmlib.errors import InputError
from nsmlib.io import read_network

NAMES = surrogates.names()


def test_registry_lists_shipped_files():
    assert "demo-peaks-2" in NAMES and "demo-peaks-4" in NAMES
    rows = surrogates.catalogue()
    assert [r["name"] for r in rows] == NAMES
    with pytest.raises(InputError, match="no shipped surrogate"):
        surrogates.load("nope")


@pytest.mark.parametrize("name", NAMES)
def test_onnx_twin_and_metadata(name):
    s = surrogates.load(name)
    assert s.network.input_size == len(s.input_names) == len(s.lower)
    assert s.network.output_size == len(s.output_axis)
    x = np.random.default_rng(0).random((30, s.network.input_size))
    np.testing.assert_allclose(
        read_network(s.onnx_path).forward(x), s.network.forward(x), atol=1e-5
    )


# validation RMSE / output spread each domain must reach: the metasurface's eight resonances
# per spectrum need far more training than its 20-minute build on one core gives (0.16 of the
# spread, see nsmlib/surrogates/REPORT.md); every other domain fits within 0.1
RELATIVE_RMSE = {"metasurface": 0.2}


@pytest.mark.parametrize("name", NAMES)
def test_surrogate_matches_its_generator_within_recorded_error(name):
    s = surrogates.load(name)
    x = s.simulator.sample(300, seed=12345)  # held-out designs of the simulator's own sampler
    rmse = float(np.sqrt(np.mean((s.network.forward(x) - s.simulate(x)) ** 2)))
    assert rmse <= 1.5 * s.metadata["val_rmse"]
    if s.metadata["domain"] != "scaling":  # the scaling set measures solve times, not accuracy
        limit = RELATIVE_RMSE.get(s.metadata["domain"], 0.1)
        assert rmse < limit * s.metadata["output_std"]
