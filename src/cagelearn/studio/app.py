"""The studio's HTTP server (FastAPI): the page, and a JSON API per session.

Every route under ``/api/sessions/{id}/`` acts on that session only. Requests carry objects as
uploads (the raw file as the body, its browser name as ``?name=``, of which only the suffix is
used) and formations as JSON; no path from a request reaches the file system. Bad input gets
status 400 (413 for a body over the limit) and ``{"error": message}``.
"""

from __future__ import annotations

import json
import logging
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from importlib.resources import files
from typing import Any

import numpy as np
from fastapi import FastAPI, HTTPException, Request
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from starlette.concurrency import run_in_threadpool

from cagelearn.evaluation.proposals import plan_document, write_json_atomically
from cagelearn.geometry import WORKSPACE_HALF
from cagelearn.planning import PlanResult, PlanStats
from cagelearn.planning.schema import validate_proposals
from cagelearn.sampling import MAX_TOOLS
from cagelearn.shapes import NAMED_SHAPES
from cagelearn.studio.config import StudioConfig
from cagelearn.studio.formation import (
    edited_proposal,
    exact_figures,
    network_figures,
    parse_formation,
)
from cagelearn.studio.heatmap import DEFAULT_SIZE, label_truth, network_heatmap
from cagelearn.studio.objects import (
    BadInput,
    LoadedObject,
    named_query,
    read_upload,
    shipped_objects,
    shipped_query,
    upload_suffix,
)
from cagelearn.studio.planjob import PlanJob, parse_settings, start_plan
from cagelearn.studio.resources import Resources
from cagelearn.studio.sessions import Session, SessionStore

log = logging.getLogger(__name__)

STATIC = files("cagelearn.studio") / "static"
MAX_JSON_BYTES = 1024 * 1024


def create_app(config: StudioConfig, resources: Resources | None = None,
               warm_up: bool = True) -> FastAPI:
    """The studio's app for ``config`` (``resources``: shared ones, e.g. across tests;
    ``warm_up``: load the known cages and networks in the background at once)."""
    res = resources or Resources(config.data_root, config.load_networks)
    sessions = SessionStore(config.run_dir, res.labeller_options, config.max_sessions)
    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        yield
        sessions.close()

    app = FastAPI(title="cage studio", docs_url=None, redoc_url=None, openapi_url=None,
                  lifespan=lifespan)
    app.state.resources, app.state.sessions, app.state.config = res, sessions, config
    if warm_up:
        threading.Thread(target=res.warm_up, daemon=True, name="studio-warm-up").start()

    @app.exception_handler(BadInput)
    async def bad_input(_: Request, error: BadInput) -> JSONResponse:
        return JSONResponse({"error": str(error)}, status_code=400)

    @app.exception_handler(HTTPException)
    async def http_error(_: Request, error: HTTPException) -> JSONResponse:
        return JSONResponse({"error": error.detail}, status_code=error.status_code)

    def session_of(sid: str) -> Session:
        session = sessions.get(sid)
        if session is None:
            raise HTTPException(404, "unknown session: reload the page")
        return session

    def object_of(session: Session) -> Session:
        if session.query is None or session.labeller is None:
            raise HTTPException(409, "load an object first")
        return session

    async def body_json(request: Request) -> Any:
        data = await read_limited(request, MAX_JSON_BYTES)
        try:
            return json.loads(data or b"{}")
        except (UnicodeDecodeError, json.JSONDecodeError) as error:
            raise BadInput(f"the request is not JSON: {error}") from None

    @app.get("/", include_in_schema=False)
    def index() -> FileResponse:
        return FileResponse(str(STATIC / "index.html"), media_type="text/html")

    app.mount("/static", StaticFiles(directory=str(STATIC)), name="static")

    @app.get("/api/config")
    def api_config() -> dict[str, Any]:
        return {"kinds": [{"name": k.name, "n_disks": k.n_disks, "diameter": k.diameter,
                           "pitch": k.pitch} for k in res.kinds],
                "workspace_half": WORKSPACE_HALF, "max_tools": MAX_TOOLS,
                "named": list(NAMED_SHAPES), "shipped": shipped_objects(res.store),
                "dataset": res.store.root.name, "max_upload_bytes": config.max_upload_bytes,
                "networks": config.load_networks}

    @app.post("/api/sessions")
    def new_session() -> dict[str, str]:
        return {"id": sessions.create().id}

    @app.post("/api/sessions/{sid}/upload")
    async def upload(sid: str, request: Request, name: str = "upload") -> dict[str, Any]:
        session = session_of(sid)
        suffix = upload_suffix(name)
        data = await read_limited(request, config.max_upload_bytes)
        loaded = await run_in_threadpool(read_upload, data, name,
                                         session.new_file("upload", suffix))
        return await run_in_threadpool(show, session, loaded)

    @app.post("/api/sessions/{sid}/object")
    async def pick_object(sid: str, request: Request) -> dict[str, Any]:
        session, body = session_of(sid), await body_json(request)
        if isinstance(body, dict) and isinstance(body.get("named"), str):
            query = named_query(body["named"])
        elif (isinstance(body, dict) and isinstance(body.get("shipped"), int)
              and not isinstance(body.get("shipped"), bool)):
            query = shipped_query(res.store, body["shipped"])
        else:
            raise BadInput('pick an object with {"named": name} or {"shipped": index}')
        return await run_in_threadpool(show, session, LoadedObject(query))

    def show(session: Session, loaded: LoadedObject) -> dict[str, Any]:
        session.set_object(loaded)
        q = loaded.query
        return {"name": q.path, "kind": q.kind, "disks": q.disks.tolist(), "a_e": q.a_e,
                "n_disks": int(q.disks.shape[0]), "document": loaded.document}

    @app.post("/api/sessions/{sid}/plan", status_code=202)
    async def plan(sid: str, request: Request) -> dict[str, Any]:
        session = object_of(session_of(sid))
        settings = parse_settings(await body_json(request))
        with session.lock:
            if session.plan is not None and session.plan.state == "running":
                raise HTTPException(409, "a plan is already running in this tab")
            job = PlanJob(session.token, settings)
            session.plan = job
            query = session.query
        start_plan(job, res, query)
        return {"state": job.state}

    @app.get("/api/sessions/{sid}/plan")
    def plan_status(sid: str) -> dict[str, Any]:
        session = session_of(sid)
        job = session.plan
        if job is None:
            return {"state": "none"}
        with session.lock:
            if job.state == "done" and job.token == session.token:
                session.document = job.document
        return job.status()

    @app.post("/api/sessions/{sid}/score/label")
    async def score_label(sid: str, request: Request) -> dict[str, Any]:
        session = object_of(session_of(sid))
        formation = parse_formation(await body_json(request), res)
        return await run_in_threadpool(exact_figures, session.labeller, formation)

    @app.post("/api/sessions/{sid}/score/network")
    async def score_network(sid: str, request: Request) -> dict[str, Any]:
        session = object_of(session_of(sid))
        formation = parse_formation(await body_json(request), res)
        figures = await run_in_threadpool(network_figures, res, session.query.disks, formation)
        if figures is None:
            raise HTTPException(409, "the server runs without the networks")
        return figures

    @app.post("/api/sessions/{sid}/heatmap")
    async def heatmap(sid: str, request: Request) -> dict[str, Any]:
        session = object_of(session_of(sid))
        body = await body_json(request)
        formation = parse_formation(body.get("formation") if isinstance(body, dict) else None,
                                    res)
        moved, size = body.get("moved", len(formation.kinds) - 1), body.get("size", DEFAULT_SIZE)
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in (moved, size)):
            raise BadInput("moved and size must be integers")
        with session.lock:
            heat_id = (session.heat.id + 1) if session.heat is not None else 1
            token, disks = session.token, session.query.disks
        heat = await run_in_threadpool(network_heatmap, res, disks, formation, moved, size,
                                       heat_id)
        with session.lock:
            if session.token != token:
                raise HTTPException(409, "the object changed while its heatmap was computed")
            if session.heat is not None:
                session.heat.cancelled.set()
            session.heat = heat
            labeller = session.labeller
        threading.Thread(target=_truth, args=(heat, labeller, disks), daemon=True,
                         name="studio-truth").start()
        return heat.summary()

    @app.get("/api/sessions/{sid}/heatmap/{heat_id}/truth")
    def heatmap_truth(sid: str, heat_id: int) -> dict[str, Any]:
        heat = session_of(sid).heat
        if heat is None or heat.id != heat_id:
            raise HTTPException(404, "no such heatmap (a newer one replaced it)")
        return heat.truth()

    @app.post("/api/sessions/{sid}/export")
    async def export(sid: str, request: Request) -> dict[str, Any]:
        session = object_of(session_of(sid))
        body = await body_json(request)
        return await run_in_threadpool(export_document, session, body)

    def export_document(session: Session, body: Any) -> dict[str, Any]:
        plan_status(session.id)  # a finished plan becomes the session's document
        document = session.document or _empty_document(session)
        document = json.loads(json.dumps(document))  # a copy
        note = None
        raw = body.get("formation") if isinstance(body, dict) else None
        if raw is not None:
            formation = parse_formation(raw, res)
            if not any(_same_tools(p, formation.kinds, formation.poses)
                       for p in document["proposals"]):
                parent = body.get("parent_candidate")
                parent = parent if isinstance(parent, int) and parent >= 0 else None
                proposal = edited_proposal(res, session.labeller, session.query.disks,
                                           formation, len(document["proposals"]) + 1, parent,
                                           int(document.get("seed", 0)))
                if proposal is None:
                    note = "the current formation is not in C_cage: not exported as a proposal"
                else:
                    document["proposals"].append(proposal.to_dict())
                    note = f"the current formation is exported as proposal #{proposal.rank}"
        validate_proposals(document)
        path = write_json_atomically(session.new_file("proposals", ".json"), document)
        return {"document": document, "note": note, "file": path.name}

    def _empty_document(session: Session) -> dict[str, Any]:
        res_grid = session.labeller.grid.resolution
        resolution = {"cells_per_radius": session.labeller.cells_per_radius,
                      "step": res_grid.step, "n_theta": res_grid.n_theta,
                      "tolerance": res_grid.tolerance, "screen_cells_per_radius": None}
        empty = PlanResult([], [], "no planner run: tools placed by hand in the studio",
                           "robust", "coarse", resolution, 0, PlanStats())
        return plan_document(session.query, empty, {"made_by": "cagelearn.studio"})

    return app


async def read_limited(request: Request, limit: int) -> bytes:
    """The request body, refused with 413 past ``limit`` bytes (before it is read in full)."""
    length = request.headers.get("content-length")
    if length is not None and length.isdigit() and int(length) > limit:
        raise HTTPException(413, f"too large: {int(length):,} bytes; the limit is {limit:,}")
    chunks, total = [], 0
    async for chunk in request.stream():
        total += len(chunk)
        if total > limit:
            raise HTTPException(413, f"too large: over {limit:,} bytes")
        chunks.append(chunk)
    return b"".join(chunks)


def _truth(heat: Any, labeller: Any, object_disks: np.ndarray) -> None:
    """The heatmap's truth in the background (a labeller closed meanwhile ends it)."""
    try:
        label_truth(heat, labeller, object_disks)
    except RuntimeError:  # the object changed and its labeller was shut down
        heat.cancelled.set()


def _same_tools(entry: dict[str, Any], kinds: list[str], poses: np.ndarray) -> bool:
    """Whether a document entry has these tools (kinds in order, poses within 1e-6)."""
    mine = np.asarray(entry["tool_poses"], dtype=np.float64)
    return (list(entry["tool_kinds"]) == kinds and mine.shape == poses.shape
            and bool(np.allclose(mine, poses, atol=1e-6, rtol=0)))
