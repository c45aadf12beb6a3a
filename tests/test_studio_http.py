"""The cage studio's HTTP API without a browser: bad input, path safety, sessions, export."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from fastapi.testclient import TestClient

from cagelearn.caging.labels import CageLabel
from cagelearn.evaluation.proposals import write_plan
from cagelearn.planning import PlanBudget, plan_cages
from cagelearn.planning.inputs import read_query
from cagelearn.planning.schema import validate_proposals
from cagelearn.studio import __main__ as studio_main
from cagelearn.studio.app import create_app
from cagelearn.studio.config import StudioConfig
from cagelearn.studio.heatmap import Heatmap, label_truth
from cagelearn.studio.resources import Resources

LIMIT = 200_000
TINY = {"n_samples": 200, "n_formations": 60, "transfer_objects": 0, "refine_rounds": 1,
        "extra_sample_rounds": 0, "rescue_rounds": 1, "robust_candidates": 4,
        "robust_screen": 8, "robust_verify": 4, "robust_rounds": 0}
"""A planner budget small enough for a test (no transfer: no known set to load)."""

WASHER_HOLE = {"tool_kinds": ["disk"], "tool_poses": [[0.0, 0.0, 0.0]]}
"""A disk in the named washer's hole: a complete cage."""


@pytest.fixture(scope="module")
def resources() -> Resources:
    return Resources(Path("data/pc_band"), load_networks=False)


@pytest.fixture()
def client(tmp_path: Path, resources: Resources):
    config = StudioConfig(tmp_path / "outputs" / "studio" / "run", Path("data/pc_band"),
                          max_upload_bytes=LIMIT, load_networks=False)
    config.run_dir.mkdir(parents=True)
    with TestClient(create_app(config, resources, warm_up=False)) as c:
        c.run_dir = config.run_dir
        yield c


def session(client: TestClient) -> str:
    return client.post("/api/sessions").json()["id"]


def upload(client: TestClient, sid: str, name: str, data: bytes):
    return client.post(f"/api/sessions/{sid}/upload", params={"name": name}, content=data)


def png(image: np.ndarray) -> bytes:
    ok, buffer = cv2.imencode(".png", image)
    assert ok
    return buffer.tobytes()


def two_blobs() -> bytes:
    image = np.full((200, 300), 255, np.uint8)
    image[50:150, 20:120] = 0
    image[50:150, 180:280] = 0
    return png(image)


def mesh_bytes(kind: str) -> bytes:
    import trimesh

    if kind == "flat":
        mesh = trimesh.Trimesh([[0, 0, 0], [10, 0, 0], [10, 10, 0], [0, 10, 0]],
                               [[0, 1, 2], [0, 2, 3]])
        return mesh.export(file_type="obj").encode()
    parts = [trimesh.creation.box((5, 5, 5)), trimesh.creation.box((5, 5, 5))]
    parts[1].apply_translation((20, 0, 0))
    return trimesh.util.concatenate(parts).export(file_type="stl")


BAD = [
    ("empty.png", b"", "is empty"),
    ("broken.png", b"\x89PNG not really", "cannot read"),
    ("two.png", None, "separate"),
    ("part.exe", b"MZ", "unknown file type"),
    ("sheet.obj", "flat", "is flat"),
    ("two.stl", "pieces", "2 separate components"),
    ("bad.json", b"{not json", "JSON"),
    ("obj.json", b'{"polygon": [[0, 0], [1, 1]]}', "polygon"),
]


@pytest.mark.parametrize(("name", "data", "expected"), BAD)
def test_a_bad_upload_gets_a_clear_message_and_the_server_goes_on(client, name, data,
                                                                  expected):
    sid = session(client)
    if data is None:
        data = two_blobs()
    elif isinstance(data, str):
        data = mesh_bytes(data)
    reply = upload(client, sid, name, data)
    assert reply.status_code == 400
    message = reply.json()["error"]
    assert expected in message and name in message
    assert str(client.run_dir) not in message  # the server's paths stay its own
    assert client.get("/api/config").status_code == 200
    assert upload(client, sid, "washer.json", b"").status_code == 400


def test_an_upload_over_the_limit_is_refused_before_it_is_read(client):
    sid = session(client)
    reply = upload(client, sid, "big.png", b"\0" * (LIMIT + 1))
    assert reply.status_code == 413 and "limit" in reply.json()["error"]
    assert not list(client.run_dir.rglob("*.png"))


def test_no_path_from_a_request_reaches_the_file_system(client, tmp_path):
    sid = session(client)
    image = np.full((120, 120), 255, np.uint8)
    cv2.circle(image, (60, 60), 35, 0, -1)
    for name in ("../../../escape.png", "..\\..\\escape.png", "/etc/escape.png"):
        reply = upload(client, sid, name, png(image))
        assert reply.status_code == 200, reply.text
        assert reply.json()["name"] == "escape.png"
    written = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert written and all(p.is_relative_to(client.run_dir / "sessions" / sid) for p in written)
    assert not any("escape" in p.name for p in written)  # names are the server's own
    for bad in ("..%2F..%2Fx", "0" * 31, "g" * 32, "0" * 32):
        assert client.post(f"/api/sessions/{bad}/object", json={"named": "hook"}
                           ).status_code == 404
    assert client.get("/static/..%2F..%2Fapp.py").status_code == 404
    assert client.get("/static/studio.js").status_code == 200


def test_named_and_shipped_objects_and_bad_picks(client, resources):
    sid = session(client)
    named = client.post(f"/api/sessions/{sid}/object", json={"named": "hook"}).json()
    assert named["name"] == "named:hook" and named["n_disks"] > 10 and named["a_e"] > 0
    index = resources.store.objects[0].index
    shipped = client.post(f"/api/sessions/{sid}/object", json={"shipped": index}).json()
    assert shipped["n_disks"] == len(resources.store.objects[0].disks)
    for body in ({"named": "nope"}, {"shipped": -5}, {"shipped": True}, {}):
        reply = client.post(f"/api/sessions/{sid}/object", json=body)
        assert reply.status_code == 400 and reply.json()["error"]
    assert client.post(f"/api/sessions/{session(client)}/score/label",
                       json=WASHER_HOLE).status_code == 409  # no object yet


def test_formations_are_checked_and_labelled(client):
    sid = session(client)
    client.post(f"/api/sessions/{sid}/object", json={"named": "washer"})
    label = client.post(f"/api/sessions/{sid}/score/label", json=WASHER_HOLE).json()
    assert label["in_cage"] and label["complete_cage"] and label["labeller"] == "grid"
    for body in ({"tool_kinds": ["spoon"], "tool_poses": [[0, 0, 0]]},
                 {"tool_kinds": ["disk"], "tool_poses": [[0, "x", 0]]},
                 {"tool_kinds": ["disk"] * 5, "tool_poses": [[0, 0, 0]] * 5},
                 {"tool_kinds": ["disk"], "tool_poses": [[float("nan"), 0, 0]]}):
        reply = client.post(f"/api/sessions/{sid}/score/label",
                            content=json.dumps(body).replace("NaN", "1e999"))
        assert reply.status_code == 400, body
    assert client.post(f"/api/sessions/{sid}/score/network", json=WASHER_HOLE
                       ).status_code == 409  # this server runs without networks


def test_export_of_hand_placed_tools_validates_and_round_trips(client):
    sid = session(client)
    client.post(f"/api/sessions/{sid}/object", json={"named": "washer"})
    reply = client.post(f"/api/sessions/{sid}/export", json={"formation": WASHER_HOLE}).json()
    document = reply["document"]
    validate_proposals(document)
    (proposal,) = document["proposals"]
    assert proposal["provenance"] == {"kind": "edited"} and proposal["certificate"]["in_cage"]
    assert proposal["robustness"]["n_poses"] == 8 and proposal["hold_rate"] is None
    assert (client.run_dir / "sessions" / sid / reply["file"]).is_file()
    back = upload(client, session(client), "proposals.json", json.dumps(document).encode())
    assert back.status_code == 200
    assert back.json()["document"]["proposals"] == document["proposals"]
    assert np.allclose(back.json()["disks"], document["object_disks"])
    outside = client.post(f"/api/sessions/{sid}/export", json={"formation": {
        "tool_kinds": ["disk"], "tool_poses": [[25.0, 25.0, 0.0]]}}).json()
    assert outside["document"]["proposals"] == [] and "not in C_cage" in outside["note"]
    broken = dict(document, proposals=[dict(proposal, verified=False)])
    reply = upload(client, sid, "proposals.json", json.dumps(broken).encode())
    assert reply.status_code == 400 and "proposals/0/verified" in reply.json()["error"]


def plan(client: TestClient, sid: str, **extra) -> dict:
    reply = client.post(f"/api/sessions/{sid}/plan", json={"budget": TINY, "hold_trials": 0,
                                                           **extra})
    assert reply.status_code == 202, reply.text
    return reply.json()


def wait(client: TestClient, sid: str, timeout: float = 120.0) -> dict:
    end = time.time() + timeout
    while time.time() < end:
        status = client.get(f"/api/sessions/{sid}/plan").json()
        if status["state"] != "running":
            return status
        time.sleep(0.1)
    raise AssertionError("planning did not finish")


def test_two_tabs_planning_at_once_do_not_mix(client):
    tabs = {name: session(client) for name in ("washer", "hook")}
    disks = {}
    for name, sid in tabs.items():
        disks[name] = client.post(f"/api/sessions/{sid}/object", json={"named": name}
                                  ).json()["disks"]
    threads = [threading.Thread(target=plan, args=(client, sid)) for sid in tabs.values()]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert client.post(f"/api/sessions/{tabs['hook']}/plan", json={"budget": TINY}
                       ).status_code in (202, 409)
    for name, sid in tabs.items():
        status = wait(client, sid)
        assert status["state"] == "done", status["error"]
        document = status["document"]
        validate_proposals(document)
        assert document["object_disks"] == disks[name]
        assert [s for s, _ in status["stages"]][:3] == ["candidates", "screen", "verify"]
    wait(client, tabs["hook"])


def test_bad_plan_settings_are_refused(client):
    sid = session(client)
    client.post(f"/api/sessions/{sid}/object", json={"named": "hook"})
    for body in ({"budget": {"n_samples": -1}}, {"budget": {"spoons": 3}},
                 {"hold_trials": "many"}, {"time_limit_s": 0}, {"seed": -1}):
        reply = client.post(f"/api/sessions/{sid}/plan", json=body)
        assert reply.status_code == 400 and reply.json()["error"], body


def test_the_cli_writer_matches_the_schema(tmp_path):
    query = read_query("tests/data/drill_photo.jpg")
    result = plan_cages(query.disks, a_e=query.a_e, budget=PlanBudget(**TINY), hold_trials=1,
                        hold_top=1)
    write_plan(tmp_path, query, result, {"budget": TINY})
    document = json.loads((tmp_path / "proposals.json").read_text())
    validate_proposals(document)
    entries = document["proposals"] or document["unverified"]
    entries[0]["provenance"]["kind"] = "guessed"
    with pytest.raises(ValueError, match="provenance/kind"):
        validate_proposals(document)
    with pytest.raises(ValueError, match="object_disks/0"):
        validate_proposals(dict(document, object_disks=[[0.0, 1.0]]))


def test_the_server_binds_loopback_unless_told_and_then_warns(monkeypatch, tmp_path, capsys):
    assert studio_main.is_loopback("127.0.0.1") and studio_main.is_loopback("::1")
    assert studio_main.is_loopback("localhost") and not studio_main.is_loopback("0.0.0.0")
    assert studio_main.parse_args([]).host == "127.0.0.1"
    import uvicorn

    import cagelearn.studio.app as app_module

    monkeypatch.setattr(app_module, "create_app", lambda config: object())
    monkeypatch.setattr(uvicorn.Server, "run", lambda self, sockets=None: sockets[0].close())
    for host, warned in (("127.0.0.1", False), ("0.0.0.0", True)):
        studio_main.main(["--host", host, "--port", "0", "--outputs", str(tmp_path / "o")])
        out = capsys.readouterr()
        assert ("WARNING" in out.err) == warned
        assert f"http://{host}:" in out.out
    assert all(p.parent == tmp_path / "o" for p in (tmp_path / "o").iterdir())


def test_upload_names_are_reduced_to_a_safe_display_name():
    from cagelearn.studio.objects import BadInput, display_name, upload_suffix

    assert display_name("a/b/c.PNG") == "c.PNG" and upload_suffix("x/y.PNG") == ".png"
    assert display_name("") == "upload" and display_name("x\x00\n.png") == "x.png"
    with pytest.raises(BadInput):
        upload_suffix("noext")


def test_the_heatmap_predicts_a_region_and_scores_it_once_labelled():
    # 4 collision-free placements of a 3 x 3 grid; region-model P {0.9, 0.6, 0.1, 0.05}: the
    # expected-IoU region is the top 2 (1.5 / 2.15 against 0.9 / 1.75 and 1.6 / 3.05)
    idx = np.array([0, 2, 4, 8])
    p = np.array([0.1, 0.9, 0.6, 0.05])
    heat = Heatmap(1, 3, np.arange(3.0), np.arange(3.0), idx, p, np.zeros(4), p, 0.5, 0.0,
                   [np.zeros((1, 3))] * 4, np.argsort(-p, kind="stable"))
    assert heat.summary()["region"] == [2, 4]
    assert heat.summary()["expected_iou"] == pytest.approx(1.5 / 2.15, abs=1e-4)
    assert not heat.summary()["weak"]
    heat.true_in_cage.update({2: True, 4: False, 0: False})
    assert heat.truth()["iou"] is None and not heat.truth()["done"]
    heat.true_in_cage[8] = True
    truth = heat.truth()
    assert truth["done"] and truth["in_cage"] == [2, 8]
    assert truth["iou"] == pytest.approx(1 / 3)  # {2, 4} against {2, 8}


class _BlobLabeller:
    """A labeller with a known answer: the tool set ``[[x, y, 1 + k / 100]]`` (placement ``k``
    at ``x = y = 0``, moved elsewhere by a perturbed object pose) is in C_cage iff ``k`` is in
    ``cage``, except that placement ``fragile`` holds only where it was placed (Q_cl
    ``k / 100``); it records the placements it labelled where they were placed, in order."""

    def __init__(self, cage: set[int], fragile: int) -> None:
        self.cage, self.fragile, self.asked, self.perturbed = cage, fragile, [], 0

    def labels(self, tools):
        out = []
        for t in tools:
            k, placed = round((t[0, 2] - 1) * 100), not t[0, :2].any()
            if placed:
                self.asked.append(k)
            else:
                self.perturbed += 1
            caged = k in self.cage and (placed or k != self.fragile)
            out.append(CageLabel(q_cl=k / 100, eps_col=1.0, in_cage=caged, complete_cage=False,
                                 collision=False, method="grid", tolerance=0.0))
        return out


def test_the_heatmap_truth_certifies_the_verified_region_first_then_labels_the_rest():
    # a 6 x 6 grid, all collision-free; true C_cage: the blob {7, 8, 13, 14} and the far cell 35;
    # the region model rates cell 14 highest, the blob's cell 7 lowest of all; 7 is the
    # tightest cage but holds under no perturbed pose, so the best is 8
    size, idx = 6, np.arange(36)
    p = np.full(36, 0.02)
    p[[14, 13, 8]] = [0.9, 0.5, 0.4]
    p[7] = 0.001
    heat = Heatmap(1, size, np.arange(6.0), np.arange(6.0), idx, p, np.zeros(36), p, 0.5, 0.0,
                   [np.array([[0.0, 0.0, 1 + k / 100]]) for k in idx],
                   np.argsort(-p, kind="stable"))
    labeller = _BlobLabeller({7, 8, 13, 14, 35}, fragile=7)
    label_truth(heat, labeller, np.array([[3.0, 3.0, 1.0]]))
    v = heat.truth()["verified"]
    assert sorted(v["certified"]) == [7, 8, 13, 14] and v["closed"]  # the whole blob, grown
    assert v["best"] == 8 and v["best_q_cl"] == pytest.approx(0.08)
    assert v["best_robustness"]["n_in_cage"] == v["best_robustness"]["n_poses"] == 8
    assert labeller.perturbed == 4 * 8  # the 4 tightest certified placements, 8 poses each
    near = {k for c in (7, 8, 13, 14) for k in range(36)
            if max(abs(k // 6 - c // 6), abs(k % 6 - c % 6)) <= 1}
    assert set(labeller.asked[: v["labels"]]) == near  # the blob and its ring, nothing else
    truth = heat.truth()
    assert truth["done"] and truth["in_cage"] == [7, 8, 13, 14, 35]
    assert sorted(labeller.asked) == list(range(36))  # then every other placement, once
