"""Cage acquisition library: views, distances, retrieval, transfer, re-ranking order, noise,
queries and photos (known answers; real shipped objects)."""

from pathlib import Path

import cv2
import numpy as np
import pytest
from scipy.spatial.distance import cdist, directed_hausdorff

from cagelearn.acquisition.distances import (
    HammingIndex,
    HausdorffIndex,
    hamming_distance,
    hausdorff_distance,
    latent_matrix,
)
from cagelearn.acquisition.known import known_set
from cagelearn.acquisition.noise import gaussian_blur, opencv_sigma, salt_and_pepper
from cagelearn.acquisition.photo import read_photo
from cagelearn.acquisition.queries import novel_queries
from cagelearn.acquisition.rerank import network_order
from cagelearn.acquisition.retrieval import (
    HammingMetric,
    HausdorffMetric,
    LatentMetric,
    closest,
    random_retrieval,
)
from cagelearn.acquisition.scoring import score_retrieval, summarize
from cagelearn.acquisition.transfer import collision_free, tool_disk_list, transfer
from cagelearn.acquisition.views import binarize, query_views, rotate_image
from cagelearn.data.store import DatasetStore
from cagelearn.datasets import SHIPPED_DATASETS
from cagelearn.geometry import clearance, transform_disks
from cagelearn.render import render_object

PHOTO = Path(__file__).parent / "data" / "drill_photo.jpg"


@pytest.fixture(scope="module")
def store() -> DatasetStore:
    return DatasetStore.open(SHIPPED_DATASETS["pc_band"])


@pytest.fixture(scope="module")
def known(store):
    return known_set(store)


def test_known_set_holds_partial_cages_best_first(store, known):
    train = {r.index for r in store.objects if r.split == "train"}
    assert set(known.indices) <= train and 0 < len(known) <= len(train)
    for cages in known.cages:
        assert len(cages) >= 1 and np.all(np.diff(cages.q_cl) >= 0)
        assert np.all(cages.eps_col > cages.q_cl)
    assert known.images.shape == (len(known), 256, 256)


def test_rotating_an_image_matches_rendering_the_rotated_disks(known):
    disks, angle = known.disks[3], np.radians(37.0)
    rotated = rotate_image(render_object(disks), angle)
    rendered = render_object(transform_disks(disks, theta=angle))
    assert np.mean(binarize(rotated) != binarize(rendered)) < 0.002
    wrong_way = render_object(transform_disks(disks, theta=-angle))
    assert np.mean(binarize(rotated) != binarize(wrong_way)) > 0.01


def test_query_views_are_the_rotated_query(known):
    disks = known.disks[0]
    views = query_views(disks, n_rotations=8)
    assert views.images.shape == (8, 256, 256) and views.points.shape == (8, len(disks), 2)
    turned = transform_disks(disks, theta=views.angles[3])
    np.testing.assert_allclose(views.points[3], turned[:, :2], atol=1e-12)
    np.testing.assert_allclose(views.images[3], render_object(turned), atol=1e-5)
    image_only = query_views(image=render_object(disks), n_rotations=8)
    assert image_only.points is None
    assert np.mean(binarize(image_only.images[3]) != binarize(views.images[3])) < 0.002


def test_hausdorff_matches_scipy():
    rng = np.random.default_rng(0)
    sets = [rng.normal(size=(n, 2)) * 5 for n in (30, 100, 7)]
    for a in sets:
        for b in sets:
            expected = max(directed_hausdorff(a, b)[0], directed_hausdorff(b, a)[0])
            assert hausdorff_distance(a, b) == pytest.approx(expected, rel=1e-12)
    index = HausdorffIndex(sets)
    views = np.stack([sets[1] * s for s in (1.0, 0.5)])
    matrix = index.distances(views)
    for r in range(2):
        for k in range(3):
            assert matrix[r, k] == pytest.approx(hausdorff_distance(views[r], sets[k]))
    assert matrix[0, 1] == 0.0


def test_hamming_known_answer_and_matrix():
    a = np.zeros((16, 16), bool)
    b = np.zeros((16, 16), bool)
    a[2:6, 2:6] = True  # 16 pixels
    b[2:6, 4:10] = True  # 24 pixels, 8 shared
    xor, n = 16 + 24 - 2 * 8, 256
    assert hamming_distance(a, b) == pytest.approx(xor / n - ((16 - 24) / n) ** 2)
    assert hamming_distance(a, a) == 0.0
    rng = np.random.default_rng(1)
    known = rng.random((5, 16, 16)) < 0.3
    known[:, :, :3] = False  # pixels no known object covers
    views = rng.random((4, 16, 16)) < 0.4  # the query covers them too
    matrix = HammingIndex(known).distances(views)
    expected = [[hamming_distance(v, k) for k in known] for v in views]
    np.testing.assert_allclose(matrix, expected, atol=1e-12)


def test_latent_matrix_is_euclidean():
    rng = np.random.default_rng(2)
    q, k = rng.normal(size=(6, 8)), rng.normal(size=(4, 8))
    np.testing.assert_allclose(latent_matrix(q, k), cdist(q, k), atol=1e-9)


class ProjectionEncoder:
    """A deterministic image encoder: a fixed random projection of 8x8-pooled images."""

    def __init__(self, seed: int = 0, dim: int = 16) -> None:
        self.matrix = np.random.default_rng(seed).normal(size=(32 * 32, dim))

    def __call__(self, images: np.ndarray) -> np.ndarray:
        pooled = images.reshape(len(images), 32, 8, 32, 8).mean(axis=(2, 4))
        return (pooled.reshape(len(images), -1) @ self.matrix).astype(np.float32)


@pytest.mark.parametrize("metric", ["hausdorff", "hamming", "latent"])
def test_a_turned_known_object_is_retrieved_with_its_turn(known, metric):
    target = 7
    query = transform_disks(known.disks[target], theta=np.radians(30.0))
    views = query_views(query, n_rotations=36)
    m = {"hausdorff": lambda: HausdorffMetric(known), "hamming": lambda: HammingMetric(known),
         "latent": lambda: LatentMetric(known, ProjectionEncoder())}[metric]()
    found = closest(m.distances(views), views.angles, 3)
    assert found.objects[0] == target
    assert np.degrees(found.angles[0]) == pytest.approx(330.0)
    assert found.distances[0] == pytest.approx(0.0, abs=1e-3)
    assert np.all(np.diff(found.distances) >= 0)


def test_transfer_moves_cages_with_the_query(known):
    target, turn = 7, np.radians(30.0)
    query = transform_disks(known.disks[target], theta=turn)
    cages = known.cages[target]
    moved = transfer(cages, 2 * np.pi - turn)  # the query turned by 330 deg lines up
    for before, after in zip(tool_disk_list(known.tool_kinds, cages),
                             tool_disk_list(known.tool_kinds, moved), strict=True):
        np.testing.assert_allclose(after, transform_disks(before, theta=turn), atol=1e-9)
    free = collision_free(query, known.tool_kinds, moved)
    expected = [clearance(query, t) > 0 for t in tool_disk_list(known.tool_kinds, moved)]
    np.testing.assert_array_equal(free, expected)
    assert free.all()  # partial cages of the object itself never collide with it


def test_scores_of_the_object_itself(known):
    target = 7
    views = query_views(known.disks[target], n_rotations=36)
    found = closest(HammingMetric(known).distances(views), views.angles, 5)
    scores = score_retrieval(known.disks[target], known, found, {"cells_per_radius": 32}, 5, 2)
    assert scores.cf_top1 == 1.0 and 0 < scores.cf_top5 <= 1.0
    assert len(scores.top1) == 1 and len(scores.top25) <= 10
    assert scores.top1.in_cage[0]  # its own best cage, judged again at the dataset's resolution
    row = summarize([scores])
    assert row["cf_top1"] == 100.0 and row["cage_top1"] == 100.0 and row["n_queries"] == 1
    rnd = random_retrieval(len(known), views.angles, 5, np.random.default_rng(0))
    assert len(set(rnd.objects)) == 5 and np.isnan(rnd.distances).all()


def test_network_order():
    free = np.array([True, True, False, True, True])
    p_cage = np.array([0.9, 0.2, 0.99, 0.7, 0.4])
    q_cl = np.array([2.0, -1.0, 0.1, 1.0, -1.0])
    assert network_order(free, p_cage, q_cl, 0.5).tolist() == [3, 0, 4, 1, 2]
    assert network_order(free, p_cage, q_cl, 0.5, by="retrieval").tolist() == [0, 3, 4, 1, 2]
    assert network_order(free, p_cage, q_cl, 0.3, by="retrieval").tolist() == [0, 3, 4, 1, 2]
    assert network_order(free, p_cage, q_cl, 0.1, by="retrieval").tolist() == [0, 1, 3, 4, 2]


def test_noise():
    images = np.full((2, 64, 64), 0.5, np.float32)
    noisy = salt_and_pepper(images, 0.1, np.random.default_rng(0))
    hit = noisy != 0.5
    assert hit.mean() == pytest.approx(0.1, abs=0.01)
    assert set(np.unique(noisy[hit])) == {0.0, 1.0}
    assert opencv_sigma(61) == pytest.approx(9.5)
    spike = np.zeros((1, 81, 81), np.float32)
    spike[0, 40, 40] = 1.0
    blurred = gaussian_blur(spike, 11)[0]
    g = cv2.getGaussianKernel(11, opencv_sigma(11))
    np.testing.assert_allclose(blurred[35:46, 35:46], g @ g.T, atol=1e-6)
    with pytest.raises(ValueError, match="odd"):
        gaussian_blur(spike, 10)


def test_novel_queries_top_up_with_new_shapes(store):
    test_ids = [r.id for r in store.objects if r.split == "test"]
    queries = novel_queries(store, len(test_ids) + 2)
    assert [q.id for q in queries[: len(test_ids)]] == test_ids
    dataset_ids = {r.id for r in store.objects}
    assert all(q.id not in dataset_ids for q in queries[len(test_ids):])
    assert all(q.disks.shape[1] == 3 and len(q.disks) <= 100 for q in queries)


def test_photo_frame_maps_the_object_onto_its_pixels():
    photo = read_photo(PHOTO)
    gray = cv2.cvtColor(photo.image, cv2.COLOR_RGB2GRAY)
    cols, rows = np.round(photo.to_pixels(photo.disks[:, :2])).astype(int).T
    assert np.mean(gray[rows, cols] < 128) > 0.95  # disk centres land on the dark drill
    assert photo.disks.shape[1] == 3 and abs(photo.record.circumradius - 11.0) < 0.5


@pytest.mark.parametrize("content, message", [
    ("garbage", "cannot read"),
    ("uniform", "empty silhouette"),
    ("two", "separate pieces"),
])
def test_photo_errors(tmp_path, content, message):
    path = tmp_path / "bad.png"
    if content == "garbage":
        path.write_bytes(b"not an image")
    else:
        image = np.full((60, 80), 220, np.uint8)
        if content == "two":
            image[10:30, 5:30] = 20
            image[35:55, 45:75] = 20
        cv2.imwrite(str(path), image)
    with pytest.raises(ValueError, match=message):
        read_photo(path)
