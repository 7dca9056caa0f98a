"""Observations (docs/design.md §4): GloVe word vectors, the `semantic` provider and the R2R TSV reader.

The `scene` provider (the default) has its own tests in test_scene_features.py.
"""

from __future__ import annotations

import base64
from pathlib import Path

import numpy as np
import pytest

import gvdn.world.glove as glove
from gvdn.envs import NavigationEnv
from gvdn.errors import ConfigError, DataError
from gvdn.world import generate_house, load_house
from gvdn.world.features import (
    APPEARANCE_DIM,
    RESNET_DIM,
    RESNET_TSV_ENV,
    ResNetTSVFeatures,
    SemanticFeatures,
    feature_table,
    make_visual,
    read_resnet_tsv,
)
from gvdn.world.glove import GLOVE_DIM, embed, tokens, word_vector
from gvdn.world.house import IMAGE_AREA_PX, N_VIEWS, House
from gvdn.world.scene_features import SceneFeatures
from gvdn.world.task import choose_targets

# -- GloVe --------------------------------------------------------------------------------------


def test_glove_vectors_are_the_real_ones() -> None:
    """First components of well-known rows of glove.6B.50d.txt."""
    np.testing.assert_allclose(word_vector("the")[:3], [0.418, 0.24968, -0.41242], atol=1e-6)
    np.testing.assert_allclose(word_vector("of")[:3], [0.70853, 0.57088, -0.4716], atol=1e-6)
    vec = word_vector("fireplace")
    assert vec is not None and vec.dtype == np.float32 and vec.shape == (GLOVE_DIM,)


def test_glove_is_lazy_and_memory_mapped() -> None:
    """Only the words asked for are kept; the 400 000 × 50 matrix stays on disk."""
    assert isinstance(glove._matrix(), np.memmap)
    assert glove._matrix().shape == (400_000, GLOVE_DIM)
    embed("sofa")
    assert "sofa" in glove._vectors
    assert len(glove._vectors) < 1000


def test_multi_word_names_average_their_words() -> None:
    expected = (word_vector("kitchen") + word_vector("counter")) / 2
    np.testing.assert_allclose(embed("kitchen counter"), expected, rtol=1e-6)
    assert embed("kitchen counter").dtype == np.float32
    np.testing.assert_array_equal(embed("Kitchen#Counter"), embed("kitchen counter"))
    assert tokens("Kitchen#Counter") == ["kitchen", "counter"]


def test_unknown_words_are_skipped_or_zero() -> None:
    assert word_vector("qxzvkwj") is None
    np.testing.assert_array_equal(embed("qxzvkwj"), np.zeros(GLOVE_DIM, dtype=np.float32))
    np.testing.assert_array_equal(embed(""), np.zeros(GLOVE_DIM, dtype=np.float32))
    np.testing.assert_array_equal(embed("qxzvkwj fireplace"), embed("fireplace"))


def test_every_chosen_target_word_is_known(real_house: House) -> None:
    """A zero target vector would hide the goal from the agent."""
    for t in choose_targets(real_house):
        assert np.abs(embed(t.category)).sum() > 0, t.category


# -- semantic provider --------------------------------------------------------------------------


@pytest.fixture(scope="module", params=["house-I", "house-II", "procedural-0"])
def any_house(request: pytest.FixtureRequest) -> House:
    """Both real houses and a procedural one."""
    if request.param == "procedural-0":
        return generate_house(0)
    return request.getfixturevalue({"house-I": "house_i", "house-II": "house_ii"}[request.param])


@pytest.fixture(scope="module", params=["annotated", "line-of-sight"])
def perception(request: pytest.FixtureRequest) -> str:
    """Each perception mode."""
    return request.param


def test_semantic_table_shape_dtype_and_finiteness(any_house: House, perception: str) -> None:
    table = feature_table(any_house, "semantic", perception)
    dim = GLOVE_DIM + len(any_house.vocabulary) + APPEARANCE_DIM
    assert (
        table.shape
        == (any_house.n_poses, dim)
        == (any_house.n_poses, SemanticFeatures().dim(any_house))
    )
    assert table.dtype == np.float32
    assert np.isfinite(table).all()
    assert not table.flags.writeable
    assert feature_table(any_house, "semantic", perception) is table


def test_semantic_table_is_deterministic(any_house: House, perception: str) -> None:
    """Same house, rebuilt from scratch (fresh cache) → bit-identical table."""
    if any_house.name.startswith("procedural"):
        fresh = generate_house(0)
    else:
        fresh = load_house(any_house.name)
    np.testing.assert_array_equal(
        SemanticFeatures().table(fresh, perception),
        feature_table(any_house, "semantic", perception),
    )


def test_every_pose_gets_its_own_feature(any_house: House, perception: str) -> None:
    table = feature_table(any_house, "semantic", perception)
    assert np.unique(table, axis=0).shape[0] == any_house.n_poses


def test_semantic_feature_under_line_of_sight_reflects_the_sightings(any_house: House) -> None:
    """The area histogram is non-zero exactly for the categories seen in the view."""
    from gvdn.world.perception import sightings

    table = feature_table(any_house, "semantic", "line-of-sight")
    vocab = {c: i for i, c in enumerate(any_house.vocabulary)}
    hist = table[:, GLOVE_DIM : GLOVE_DIM + len(vocab)]
    expected = np.zeros_like(hist, dtype=bool)
    for pose in range(any_house.n_poses):
        for s in sightings(any_house, "line-of-sight").at(pose):
            expected[pose, vocab[s.category]] |= s.box[2] * s.box[3] > 0
    np.testing.assert_array_equal(hist > 0, expected)
    annotated = feature_table(any_house, "semantic", "annotated")
    assert (hist >= annotated[:, GLOVE_DIM : GLOVE_DIM + len(vocab)]).all()  # it sees more


def test_semantic_feature_reflects_the_annotations(any_house: House) -> None:
    """Annotated perception: the area histogram is non-zero exactly for the categories
    annotated in the view (the provider as it was before docs/design.md §4a)."""
    table = feature_table(any_house, "semantic", "annotated")
    vocab = {c: i for i, c in enumerate(any_house.vocabulary)}
    hist = table[:, GLOVE_DIM : GLOVE_DIM + len(vocab)]
    expected = np.zeros_like(hist, dtype=bool)
    for obj in any_house.objects:
        for vp, views in obj.views.items():
            for view, (_, _, w, h) in zip(views.view_indices, views.boxes, strict=True):
                if obj.category is not None and w * h > 0:
                    expected[
                        any_house.viewpoint_index[vp] * N_VIEWS + view, vocab[obj.category]
                    ] = True
    np.testing.assert_array_equal(hist > 0, expected)
    empty = ~expected.any(axis=1)
    assert empty.any() and (table[empty, :GLOVE_DIM] == 0).all()
    assert (hist <= 1.0).all()


def test_semantic_histogram_value_is_sqrt_of_box_area(house_i: House) -> None:
    """Single-instance `fireplace`: its column is sqrt(box area / image area) in each view."""
    (object_id,) = house_i.categories["fireplace"]
    col = GLOVE_DIM + house_i.vocabulary.index("fireplace")
    table = feature_table(house_i, "semantic", "annotated")
    for vp, views in house_i.objects[object_id].views.items():
        for view, (_, _, w, h) in zip(views.view_indices, views.boxes, strict=True):
            pose = house_i.viewpoint_index[vp] * N_VIEWS + view
            assert table[pose, col] == pytest.approx(np.sqrt(w * h / IMAGE_AREA_PX), rel=1e-6)


# -- resnet-tsv provider ------------------------------------------------------------------------


def tsv_row(scan: str, viewpoint: str, feats: np.ndarray) -> str:
    """One row as R2R's precompute script writes it (csv.DictWriter, tab, no header)."""
    encoded = base64.b64encode(feats.astype(np.float32).tobytes()).decode("ascii")
    return "\t".join([scan, viewpoint, "640", "480", "60", encoded])


@pytest.fixture(scope="module")
def tsv_house() -> House:
    """A procedural house for the TSV tests."""
    return generate_house(2)


@pytest.fixture(scope="module")
def tsv_features(tsv_house: House) -> dict[str, np.ndarray]:
    """Fake post-ReLU ResNet features, viewpoint → (36, 2048) float32."""
    rng = np.random.default_rng(0)
    return {
        vp.id: rng.gamma(0.5, 1.0, size=(N_VIEWS, RESNET_DIM)).astype(np.float32)
        for vp in tsv_house.viewpoints
    }


def write_tsv(path: Path, rows: list[str], newline: str = "\r\n") -> Path:
    """Write the rows; R2R's csv.DictWriter ends lines with CRLF."""
    path.write_text("".join(r + newline for r in rows), newline="")
    return path


@pytest.fixture(scope="module")
def tsv_path(
    tmp_path_factory: pytest.TempPathFactory, tsv_house: House, tsv_features: dict
) -> Path:
    """A TSV with the house's rows and a foreign scan's row interleaved."""
    rows = [tsv_row(tsv_house.scan, vp, f) for vp, f in tsv_features.items()]
    rows.insert(3, tsv_row("otherScan00", "0" * 32, np.ones((N_VIEWS, RESNET_DIM))))
    return write_tsv(tmp_path_factory.mktemp("tsv") / "ResNet-152-imagenet.tsv", rows)


def expected_table(house: House, features: dict[str, np.ndarray]) -> np.ndarray:
    return np.concatenate([features[vp.id] for vp in house.viewpoints])


@pytest.mark.parametrize("newline", ["\r\n", "\n"])
def test_tsv_reads_back_exactly(
    tmp_path: Path, tsv_house: House, tsv_features: dict, newline: str
) -> None:
    rows = [tsv_row(tsv_house.scan, vp, f) for vp, f in tsv_features.items()]
    path = write_tsv(tmp_path / "f.tsv", rows, newline)
    found = read_resnet_tsv(path, tsv_house.scan)
    assert set(found) == set(tsv_features)
    for vp, feats in tsv_features.items():
        np.testing.assert_array_equal(found[vp], feats)
    table = ResNetTSVFeatures(path).table(tsv_house)
    assert table.dtype == np.float32 and table.shape == (tsv_house.n_poses, RESNET_DIM)
    np.testing.assert_array_equal(table, expected_table(tsv_house, tsv_features))


def test_tsv_skips_other_scans(tsv_path: Path, tsv_house: House, tsv_features: dict) -> None:
    assert set(read_resnet_tsv(tsv_path, tsv_house.scan)) == set(tsv_features)
    assert set(read_resnet_tsv(tsv_path, "otherScan00")) == {"0" * 32}


def test_env_observes_tsv_features(tsv_path: Path, tsv_house: House, tsv_features: dict) -> None:
    """NavigationEnv(visual="resnet-tsv:PATH"): obs = the view's 2048 features ⊕ GloVe(target)."""
    env = NavigationEnv(tsv_house, visual=f"resnet-tsv:{tsv_path}", noise=0.0)
    assert env.observation_space.shape == (RESNET_DIM + GLOVE_DIM,)
    obs, info = env.reset(seed=0)
    for _ in range(20):
        vp, h, e = info["pose"]
        np.testing.assert_array_equal(obs[:RESNET_DIM], tsv_features[vp][12 * e + h])
        np.testing.assert_array_equal(obs[RESNET_DIM:], embed(info["target"]))
        assert env.observation_space.contains(obs)
        obs, _, terminated, truncated, info = env.step(int(env.np_random.integers(5)))
        if terminated or truncated:
            obs, info = env.reset()


def test_tsv_path_from_the_environment_variable(
    monkeypatch: pytest.MonkeyPatch, tsv_path: Path, tsv_house: House, tsv_features: dict
) -> None:
    monkeypatch.setenv(RESNET_TSV_ENV, str(tsv_path))
    provider = make_visual("resnet-tsv")
    assert provider == ResNetTSVFeatures(tsv_path)
    np.testing.assert_array_equal(
        provider.table(tsv_house), expected_table(tsv_house, tsv_features)
    )
    monkeypatch.delenv(RESNET_TSV_ENV)
    with pytest.raises(ConfigError, match=RESNET_TSV_ENV):
        make_visual("resnet-tsv")


@pytest.mark.parametrize(
    "features",
    [
        base64.b64encode(np.zeros((N_VIEWS, RESNET_DIM - 1), np.float32).tobytes()).decode(),
        "not*base64!",
        None,  # a row cut short: no features column at all
    ],
    ids=["wrong-size", "bad-base64", "missing-field"],
)
def test_malformed_row_is_a_one_line_data_error(
    tmp_path: Path, tsv_house: House, tsv_features: dict, features: str | None
) -> None:
    rows = [tsv_row(tsv_house.scan, vp, f) for vp, f in list(tsv_features.items())[:2]]
    vp = tsv_house.viewpoints[5].id
    fields = [tsv_house.scan, vp, "640", "480", "60"] + ([features] if features else [])
    path = write_tsv(tmp_path / "bad.tsv", [*rows, "\t".join(fields)])
    with pytest.raises(DataError) as caught:
        ResNetTSVFeatures(path).table(tsv_house)
    message = str(caught.value)
    assert "\n" not in message and "row 3" in message and str(path) in message


def test_missing_viewpoint_or_file_is_a_data_error(
    tmp_path: Path, tsv_house: House, tsv_features: dict
) -> None:
    items = list(tsv_features.items())
    path = write_tsv(
        tmp_path / "short.tsv", [tsv_row(tsv_house.scan, vp, f) for vp, f in items[1:]]
    )
    with pytest.raises(DataError, match=items[0][0]):
        ResNetTSVFeatures(path).table(tsv_house)
    with pytest.raises(DataError, match="not found"):
        ResNetTSVFeatures(tmp_path / "absent.tsv").table(tsv_house)


def test_unknown_provider_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="unknown visual features"):
        make_visual("pixels")
    assert isinstance(make_visual("semantic"), SemanticFeatures)
    assert isinstance(make_visual("scene"), SceneFeatures)
