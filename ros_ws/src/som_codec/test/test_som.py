"""SOM library: topology, codes, exact decoding, determinism and files."""
import numpy as np
import pytest

from som_codec.codec import Codec, CodecConfig
from som_codec.som import SOM, SomConfig, SomFileError, save_npz


@pytest.fixture(scope='module')
def square():
    return np.random.default_rng(1).uniform(0, 1, (3000, 2))


@pytest.fixture(scope='module')
def som(square):
    return SOM.fit(square, SomConfig(rows=10, cols=10, epochs=15))


def test_topology_is_preserved_on_a_toy_grid(som, square):
    assert som.topographic_error(square) < 0.05
    # Neighbouring units hold neighbouring prototypes: adjacent ~ 1/9 apart, far units far apart.
    w = som.weights.reshape(10, 10, 2)
    adjacent = np.linalg.norm(w[:, 1:] - w[:, :-1], axis=-1).mean()
    assert 0.05 < adjacent < 0.2
    corners = np.linalg.norm(w[0, 0] - w[-1, -1])
    assert corners > 0.9
    assert som.quantisation_error(square) < 0.06


def test_encode_gives_a_sparse_distribution(som, square):
    p = som.encode(square[:50])
    assert p.shape == (50, 100)
    np.testing.assert_allclose(p.sum(-1), 1.0, atol=1e-12)
    assert (p >= 0).all()
    top10 = np.sort(p, axis=-1)[:, -10:].sum(-1)
    assert top10.min() > 0.9  # a few units around the best match carry the code


def test_decode_inverts_encode(som, square):
    x = np.random.default_rng(5).uniform(0.05, 0.95, (200, 2))
    assert som.decode_rms(x) < 1e-4                      # log-linear decode: exact up to rounding
    assert som.decode_rms(x, method='mean') < 0.05       # probability-weighted prototypes: coarser
    with pytest.raises(ValueError, match='decode method'):
        som.decode(som.encode(x[:1]), method='mode')


def test_an_imperfect_code_decodes_near_its_value():
    # 5-d values around a 2-d sheet, as joint postures are: the small probabilities far from the
    # peak pin an exact code's value down, and an imperfect code (a network's output) gets them wrong.
    rng = np.random.default_rng(2)
    u = rng.uniform(0, 1, (4000, 2))
    x = np.column_stack([u, 0.5 + 0.3 * np.sin(3 * u[:, :1]), 0.2 + 0.5 * u[:, 1:] * u[:, :1],
                         rng.uniform(0.3, 0.7, (4000, 1))])
    som = SOM.fit(x, SomConfig(rows=12, cols=12, epochs=15))
    t = x[:300]
    assert som.decode_rms(t) < 1e-3
    p = som.encode(t) * np.exp(np.random.default_rng(3).normal(0, 0.3, (300, som.units)))
    p /= p.sum(-1, keepdims=True)
    def rms(decoded):
        return np.sqrt(((decoded - t) ** 2).mean())
    local = rms(som.decode(p))
    mean = p @ som.weights
    everywhere = som._loglinear(p, mean, 1e-12, 1e-10, som.units)   # the exact fit over all units
    assert local < rms(everywhere) / 3
    assert local < rms(mean)
    assert local < 0.06


def test_the_same_seed_gives_the_same_map(square):
    a = SOM.fit(square, SomConfig(rows=6, cols=6, epochs=3, seed=4))
    b = SOM.fit(square, SomConfig(rows=6, cols=6, epochs=3, seed=4))
    c = SOM.fit(square, SomConfig(rows=6, cols=6, epochs=3, seed=5))
    np.testing.assert_array_equal(a.weights, b.weights)
    assert not np.array_equal(a.weights, c.weights)


def test_save_load_round_trip_is_exact(som, tmp_path):
    path = tmp_path / 'som.npz'
    som.save(path)
    back = SOM.load(path)
    np.testing.assert_array_equal(back.weights, som.weights)
    assert back.temperature == som.temperature and back.config == som.config
    x = np.array([[0.3, 0.7]])
    np.testing.assert_array_equal(back.encode(x), som.encode(x))


def test_bad_files_fail_clearly(som, tmp_path):
    with pytest.raises(SomFileError, match='no such file'):
        SOM.load(tmp_path / 'absent.npz')
    junk = tmp_path / 'junk.npz'
    junk.write_bytes(b'\x00not a zip' * 10)
    with pytest.raises(SomFileError, match='not a readable'):
        SOM.load(junk)
    old = tmp_path / 'old.npz'
    save_npz(old, {'format_version': np.array(0), **som.arrays()})
    with pytest.raises(SomFileError, match='format version 0'):
        SOM.load(old)
    wrong = tmp_path / 'wrong.npz'
    arrays = som.arrays()
    arrays['weights'] = arrays['weights'][:50]
    save_npz(wrong, {'format_version': np.array(1), **arrays})
    with pytest.raises(SomFileError, match='do not fit a 10x10 map'):
        SOM.load(wrong)


def test_codec_groups_and_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    steps = rng.uniform(0.2, 0.8, (6, 20, 43))
    steps[:, :, :2] = rng.choice([0.1, 0.5, 0.8], (6, 1, 2))
    cfg = CodecConfig()
    for m in ('language', 'vision', 'motor'):
        getattr(cfg, m).epochs = 2
    codec = Codec.fit(steps, cfg, log=None)
    assert codec.io_size == 64 + 64 + 576 == 704  # the paper's IO layer size
    code = codec.encode(steps[0])
    for group in codec.groups.values():
        np.testing.assert_allclose(code[:, group].sum(-1), 1.0, atol=1e-9)
    np.testing.assert_allclose(codec.decode(code), steps[0], atol=5e-3)
    codec.save(tmp_path / 'codec.npz')
    back = Codec.load(tmp_path / 'codec.npz')
    np.testing.assert_array_equal(back.encode(steps[0]), code)


def test_an_npz_saved_under_a_name_without_its_suffix_is_whole(tmp_path):
    """np.savez adds .npz to a path without it; save_npz gives it a file, so 'codec' is the archive itself."""
    from som_codec.som import FORMAT_VERSION, load_npz
    save_npz(tmp_path / 'codec', {'format_version': np.array(FORMAT_VERSION), 'w': np.arange(4)})
    assert sorted(p.name for p in tmp_path.iterdir()) == ['codec']
    assert load_npz(tmp_path / 'codec')['w'].tolist() == [0, 1, 2, 3]


def _grid_without(held):
    values = np.round(np.arange(9) * 0.1, 1)
    return np.array([(v, n) for v in values for n in values if (v, n) not in held])


def test_a_factorised_language_code_gives_an_untrained_combination_its_trained_verb_and_noun_codes(tmp_path):
    """The paper's 2-D map codes an untrained (verb, noun) like a trained neighbour of another verb; the
    factorised code is the trained verb's half beside the trained noun's."""
    from som_codec.som import FactorisedSOM
    held = {(0.1, 0.2), (0.8, 0.0)}
    train = _grid_without(held)
    joint, factorised = SOM.fit(train, SomConfig(epochs=60)), FactorisedSOM.fit(train, SomConfig(epochs=60))
    assert factorised.units == 64 and factorised.shape == '1x32 + 1x32' and factorised.softmax_groups == (32, 32)
    for v, n in held:
        x = np.array([[v, n]])
        code = factorised.encode(x)[0]
        same_verb = factorised.encode(train[train[:, 0] == v][:1])[0]
        same_noun = factorised.encode(train[train[:, 1] == n][:1])[0]
        np.testing.assert_allclose(code[:32], same_verb[:32], atol=1e-12)
        np.testing.assert_allclose(code[32:], same_noun[32:], atol=1e-12)
        np.testing.assert_allclose([code[:32].sum(), code[32:].sum()], [1, 1])   # a distribution each
        np.testing.assert_allclose(factorised.decode(code[None])[0], [v, n], atol=1e-6)
        # The joint map's nearest trained code (in KL) is of another verb for both of these.
        codes = joint.encode(train)
        p = joint.encode(x)[0]
        nearest = train[np.argmin((p * (np.log(p) - np.log(codes))).sum(-1))]
        assert nearest[0] != v
    # Saved in a codec and loaded back, it is still factorised and codes the same.
    steps = np.random.default_rng(0).uniform(0.1, 0.9, (len(train), 3, 43))
    steps[:, :, :2] = train[:, None]
    small = dict(vision=SomConfig(rows=3, cols=3, epochs=1), motor=SomConfig(rows=3, cols=3, epochs=1))
    codec = Codec.fit(steps, CodecConfig(language_code='factorised', **small), log=None)
    codec.save(tmp_path / 'codec.npz')
    back = Codec.load(tmp_path / 'codec.npz')
    assert back.language_code == 'factorised' and back.softmax_groups == (32, 32, 9, 9)
    assert Codec.fit(steps, CodecConfig(**small), log=None).language_code == 'joint'
    np.testing.assert_array_equal(back.encode(steps), codec.encode(steps))
    with pytest.raises(ValueError, match='language_code must be one of joint, factorised'):
        CodecConfig(language_code='split')


def test_a_factorised_motor_code_makes_every_joint_error_a_loss_of_its_own(tmp_path):
    """On one 2-D map of 35 joints moving together, an error of RMS 0.02 in every joint barely changes the
    code (the KL the network is trained on); with a 1-D map per joint it changes every joint's distribution."""
    from som_codec.som import FactorisedSOM
    rng = np.random.default_rng(0)
    latent, mix = rng.uniform(0, 1, (4000, 3)), rng.normal(0, 2, (3, 35))
    postures = 0.5 + 0.3 * np.sin(latent @ mix + rng.uniform(0, 6, 35))     # 35 joints driven by 3 causes
    joint = SOM.fit(postures, SomConfig(rows=12, cols=12, epochs=4))
    factorised = FactorisedSOM.fit(postures, SomConfig(rows=35, cols=16, temperature=2.0), spread='even')
    assert factorised.softmax_groups == (16,) * 35 and factorised.shape == '35 x 1x16'
    # Evenly spread, each joint's map reaches its least and greatest value; a Kohonen map's ends draw in.
    ends = np.array([[p.weights.min(), p.weights.max()] for p in factorised.parts])
    np.testing.assert_allclose(ends, np.stack([postures.min(0), postures.max(0)], 1))
    kohonen = FactorisedSOM.fit(postures, SomConfig(rows=35, cols=16, epochs=4, temperature=2.0))
    assert all(p.weights.min() > lo + 1e-3 for p, lo in zip(kohonen.parts, postures.min(0)))
    with pytest.raises(ValueError, match="spread is 'kohonen' or 'even', not 'uniform'"):
        FactorisedSOM.fit(postures, SomConfig(rows=35, cols=16), spread='uniform')
    # A joint that never moves still codes (its map spans 2e-3 about the value) and decodes.
    still = SOM.even(np.full(50, 0.3), SomConfig(rows=1, cols=16))
    np.testing.assert_allclose(still.decode(still.encode(np.array([[0.3]]))), [[0.3]], atol=1e-9)
    probe = postures[:300]
    moved = probe + rng.normal(0, 0.02, probe.shape)

    def kl(som):
        p, q = som.encode(probe), som.encode(moved)
        return float((p * (np.log(p + 1e-300) - np.log(q + 1e-300))).sum(-1).mean())
    assert kl(factorised) > 100 * kl(joint)
    assert np.sqrt(((factorised.decode(factorised.encode(probe)) - probe) ** 2).mean()) < 0.005
    # In a codec: a softmax group per joint after the language and vision maps', saved and loaded as it was.
    steps = np.random.default_rng(1).uniform(0.1, 0.9, (20, 30, 43))
    small = dict(language=SomConfig(rows=3, cols=3, epochs=1), vision=SomConfig(rows=3, cols=3, epochs=1),
                 motor_joint=SomConfig(rows=1, cols=4, epochs=1))
    codec = Codec.fit(steps, CodecConfig(motor_code='factorised', **small), log=None)
    assert codec.softmax_groups == (9, 9) + (4,) * 35 and codec.io_size == 9 + 9 + 140
    codec.save(tmp_path / 'codec.npz')
    back = Codec.load(tmp_path / 'codec.npz')
    assert back.motor_code == 'factorised' and back.language_code == 'joint'
    np.testing.assert_array_equal(back.encode(steps), codec.encode(steps))
    assert Codec.fit(steps, CodecConfig(**small), log=None).motor_code == 'joint'
    with pytest.raises(ValueError, match='motor_code must be one of joint, factorised'):
        CodecConfig(motor_code='per-arm')
