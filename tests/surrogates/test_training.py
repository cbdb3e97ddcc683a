import numpy as np

from nsmlib.physics.peaks import peaks
from nsmlib.surrogates.training import train_mlp


def test_tiny_surrogate_trains_and_is_deterministic():
    rng = np.random.default_rng(0)
    X = rng.random((1500, 2))
    Y = peaks(X, outputs=8)
    a = train_mlp(X, Y, [16, 16], epochs=120, batch_size=64, seed=3, progress=False)
    b = train_mlp(X, Y, [16, 16], epochs=120, batch_size=64, seed=3, progress=False)
    assert a.val_rmse < 0.5 * a.output_std
    np.testing.assert_array_equal(a.network.layers[0].weight, b.network.layers[0].weight)
    assert a.network.hidden_sizes == [16, 16]
