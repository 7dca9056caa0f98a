"""Visual features of every pose, behind one interface with several providers.

The paper feeds the central agent a mean-pooled ResNet-152 feature of the current image
(A.1). Matterport3D images are licence-gated, so three providers exist (`DEFAULT_VISUAL` names
the default; ``docs/perception.md`` has the measurement that chose it):

* ``scene`` (`gvdn.world.scene_features`) — **not pixels**: what a camera at the pose
  would show, from what the run's perception sees and the house's real geometry: word vectors
  of the seen categories per image column (box-area weighted), the viewpoints in line of sight
  and the navigable ones in view with binned distances, the objects in view, where the room
  lies and the camera pitch. Same dimension in every house; neighbouring headings get similar
  features, as images would.
* ``semantic`` — **not pixels**: the box-area-weighted mean GloVe vector of the categories the
  perception sees in the view, the per-house category histogram of box areas, and a fixed
  pseudo-random "appearance code" per (scan, viewpoint, view) so that views without objects
  stay distinguishable. The code is unrelated between neighbouring headings, so a network must
  memorise poses; its size depends on the house's vocabulary.
* ``resnet-tsv`` — the standard R2R/MatterSim precomputed ``ResNet-152-imagenet.tsv``
  (scanId, viewpointId, image_w, image_h, vfov, base64 float32 36×2048) for users with
  Matterport3D access: the paper's setting (real pixels: the perception does not enter).

A provider turns a house and a perception into a ``(n_poses, dim)`` float32 table, computed
once per (house, provider, perception) and cached on the house.
"""

from __future__ import annotations

import base64
import csv
import hashlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from gvdn.errors import ConfigError, DataError
from gvdn.world.files import bounded_lines
from gvdn.world.glove import GLOVE_DIM, embed
from gvdn.world.house import IMAGE_AREA_PX, N_VIEWS, House
from gvdn.world.perception import Perception, make_perception, sightings
from gvdn.world.scene_features import SceneFeatures

APPEARANCE_DIM = 64
RESNET_DIM = 2048
RESNET_TSV_ENV = "GVDN_RESNET_TSV"
TSV_FIELDS = ("scanId", "viewpointId", "image_w", "image_h", "vfov", "features")
DEFAULT_VISUAL = "scene"
VISUAL_NAMES = ("scene", "scene:no-appearance", "semantic", "resnet-tsv[:PATH]")


class VisualFeatures(Protocol):
    """Anything that turns a house into one feature vector per pose."""

    name: str

    def table(self, house: House, perception: Perception) -> NDArray[np.float32]:
        """Return the ``(house.n_poses, dim)`` float32 feature table under a perception."""
        ...


@dataclass(frozen=True)
class SemanticFeatures:
    """Seen-object features plus a fixed appearance code (see the module docstring)."""

    appearance_dim: int = APPEARANCE_DIM
    name: str = "semantic"

    def dim(self, house: House) -> int:
        """Feature size for a house: GloVe + its vocabulary + the appearance code."""
        return GLOVE_DIM + len(house.vocabulary) + self.appearance_dim

    def table(
        self, house: House, perception: str | Perception | None = None
    ) -> NDArray[np.float32]:
        """The ``(n_poses, dim)`` table; with ``annotated`` perception exactly the table of
        REVERIE's boxes (the provider before docs/design.md §4a)."""
        vocab = {c: i for i, c in enumerate(house.vocabulary)}
        vectors = {c: embed(c) for c in vocab}
        area = np.zeros((house.n_poses, len(vocab)), dtype=np.float64)
        seen = sightings(house, perception)
        objects = house.objects
        for pose, oid, (_, _, w, h) in zip(
            seen.pose.tolist(), seen.object_id.tolist(), seen.box.tolist(), strict=True
        ):
            area[pose, vocab[str(objects[oid].category)]] += w * h / IMAGE_AREA_PX
        area = np.minimum(area, 1.0)
        total = area.sum(axis=1, keepdims=True)
        word_matrix = np.stack([vectors[c] for c in vocab]) if vocab else np.zeros((0, GLOVE_DIM))
        semantic = np.divide(
            area @ word_matrix, total, out=np.zeros((house.n_poses, GLOVE_DIM)), where=total > 0
        )
        return np.concatenate(
            [semantic, np.sqrt(area), appearance_codes(house, self.appearance_dim)], axis=1
        ).astype(np.float32)


def appearance_codes(house: House, dim: int) -> NDArray[np.float64]:
    """A fixed unit-variance Gaussian code per pose, seeded by (scan, viewpoint id, view)."""
    out = np.empty((house.n_poses, dim))
    for v, vp in enumerate(house.viewpoints):
        for view in range(N_VIEWS):
            digest = hashlib.sha256(f"{house.scan}/{vp.id}/{view}".encode()).digest()
            rng = np.random.default_rng(int.from_bytes(digest[:8], "little"))
            out[v * N_VIEWS + view] = rng.standard_normal(dim) / np.sqrt(dim) * 4.0
    return out


@dataclass(frozen=True)
class ResNetTSVFeatures:
    """Precomputed R2R ResNet-152 ImageNet features read from ``ResNet-152-imagenet.tsv``."""

    path: Path
    name: str = "resnet-tsv"

    def table(
        self, house: House, perception: str | Perception | None = None
    ) -> NDArray[np.float32]:
        """The ``(n_poses, 2048)`` table; every viewpoint of the house must be in the file.
        Pixels see what they see: the perception does not enter."""
        found = read_resnet_tsv(self.path, house.scan)
        out = np.empty((house.n_poses, RESNET_DIM), dtype=np.float32)
        for v, vp in enumerate(house.viewpoints):
            if vp.id not in found:
                raise DataError(f"{self.path}: no features for {house.scan} viewpoint {vp.id}")
            out[v * N_VIEWS : (v + 1) * N_VIEWS] = found[vp.id]
        return out


TSV_FIELD_LIMIT = 1024 * 1024
"""the longest field of a feature TSV row (a row's base64 features are 393,216 characters)"""
TSV_LINE_LIMIT = 2 * TSV_FIELD_LIMIT
"""the longest row read (each line is read that far only: ``/dev/zero`` has no line end)"""


def read_resnet_tsv(path: Path, scan: str) -> dict[str, NDArray[np.float32]]:
    """Read one scan's rows of an R2R feature TSV: viewpoint → (36, 2048) float32."""
    csv.field_size_limit(TSV_FIELD_LIMIT)  # streamed by row; a row without end stops here
    out = {}
    try:
        with path.open(newline="") as f:
            lines = bounded_lines(path, f, TSV_LINE_LIMIT, "feature TSV")
            for n, row in enumerate(csv.DictReader(lines, delimiter="\t", fieldnames=TSV_FIELDS)):
                if row["scanId"] != scan:
                    continue
                try:
                    raw = base64.b64decode(row["features"], validate=True)
                    feats = np.frombuffer(raw, dtype=np.float32).reshape(N_VIEWS, RESNET_DIM)
                except (ValueError, TypeError):
                    raise DataError(
                        f"{path}: row {n + 1} has no 36x2048 float32 features"
                    ) from None
                out[row["viewpointId"]] = feats
    except FileNotFoundError:
        raise DataError(f"{path}: file not found") from None
    except csv.Error as exc:  # a field over TSV_FIELD_LIMIT: not a feature file
        raise DataError(f"{path}: not a feature TSV ({exc})") from None
    return out


def make_visual(spec: str | VisualFeatures | None = None) -> VisualFeatures:
    """A provider from a name (None: `DEFAULT_VISUAL`): ``scene``, ``scene:no-appearance``
    (without its appearance stand-in), ``semantic``,
    ``resnet-tsv`` (path from $GVDN_RESNET_TSV) or ``resnet-tsv:/path/to/ResNet-152-imagenet.tsv``;
    a provider object passes through."""
    if spec is None:
        spec = DEFAULT_VISUAL
    if not isinstance(spec, str):
        return spec
    kind, _, arg = spec.partition(":")
    if kind == "scene" and arg in ("", "no-appearance"):
        return SceneFeatures(appearance=not arg, name=spec)
    if kind == "semantic" and not arg:
        return SemanticFeatures()
    if kind == "resnet-tsv":
        path = arg or os.environ.get(RESNET_TSV_ENV)
        if not path:
            raise ConfigError(
                f"resnet-tsv needs a file: use resnet-tsv:PATH or set {RESNET_TSV_ENV}"
            )
        return ResNetTSVFeatures(Path(path))
    raise ConfigError(f"unknown visual features {spec!r}: use {', '.join(VISUAL_NAMES)}")


def feature_table(
    house: House,
    spec: str | VisualFeatures | None = None,
    perception: str | Perception | None = None,
) -> NDArray[np.float32]:
    """The house's feature table for a provider and a perception (defaults: `DEFAULT_VISUAL`,
    line-of-sight), computed once and cached on the house."""
    provider = make_visual(spec)
    perception = make_perception(perception)
    key = ("features", provider, perception)
    if key not in house.cache:
        table = provider.table(house, perception)
        table.setflags(write=False)
        house.cache[key] = table
    return house.cache[key]
