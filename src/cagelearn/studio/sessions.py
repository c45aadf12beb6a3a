"""Per-tab state, keyed by a random id: the object, its labeller, the plan, the heatmap.

The page makes a session when it loads and names it in every request, so two tabs (even of
one browser) never see each other's object or results. A session writes only inside its own
folder, ``<run_dir>/sessions/<id>/``, under names the server makes.
"""

from __future__ import annotations

import re
import secrets
import threading
from collections import OrderedDict
from pathlib import Path
from typing import Any

from cagelearn.planning.inputs import ObjectQuery
from cagelearn.planning.labelling import ThreadedLabeller
from cagelearn.studio.heatmap import Heatmap
from cagelearn.studio.objects import LoadedObject
from cagelearn.studio.planjob import PlanJob

SESSION_ID = re.compile(r"[0-9a-f]{32}")


class Session:
    """One tab's state (see the module docstring); ``lock`` guards changes."""

    def __init__(self, sid: str, folder: Path, labeller_options: dict[str, Any]) -> None:
        self.id, self._folder = sid, folder
        self.lock = threading.Lock()
        self.labeller_options = labeller_options
        self.token = 0  # which object: a plan made for an older one is dropped
        self.query: ObjectQuery | None = None
        self.labeller: ThreadedLabeller | None = None
        self.document: dict[str, Any] | None = None
        self.plan: PlanJob | None = None
        self.heat: Heatmap | None = None
        self.n_files = 0

    def new_file(self, stem: str, suffix: str) -> Path:
        """A fresh path ``<folder>/<n>-<stem><suffix>`` (``stem`` and ``suffix`` from the
        server, never from a request), the folder made on first use."""
        self._folder.mkdir(parents=True, exist_ok=True)
        self.n_files += 1
        return self._folder / f"{self.n_files:03d}-{stem}{suffix}"

    def set_object(self, loaded: LoadedObject) -> None:
        """Show ``loaded``: a new labeller at the verifying resolution; the plan, heatmap and
        document of the previous object are dropped."""
        labeller = ThreadedLabeller(loaded.query.disks, **self.labeller_options)
        with self.lock:
            old, self.labeller = self.labeller, labeller
            self.token += 1
            self.query, self.document, self.plan = loaded.query, loaded.document, None
            if self.heat is not None:
                self.heat.cancelled.set()
            self.heat = None
        if old is not None:
            old.close()

    def close(self) -> None:
        if self.heat is not None:
            self.heat.cancelled.set()
        if self.labeller is not None:
            self.labeller.close()


class SessionStore:
    """Sessions by id, at most ``limit`` (the least recently used dropped beyond)."""

    def __init__(self, run_dir: Path, labeller_options: dict[str, Any], limit: int) -> None:
        self.run_dir, self.labeller_options, self.limit = run_dir, labeller_options, limit
        self._sessions: OrderedDict[str, Session] = OrderedDict()
        self._lock = threading.Lock()

    def create(self) -> Session:
        sid = secrets.token_hex(16)
        session = Session(sid, self.run_dir / "sessions" / sid, self.labeller_options)
        with self._lock:
            self._sessions[sid] = session
            dropped = []
            while len(self._sessions) > self.limit:
                dropped.append(self._sessions.popitem(last=False)[1])
        for old in dropped:
            old.close()
        return session

    def get(self, sid: str) -> Session | None:
        """The session ``sid`` (None for an unknown or malformed id)."""
        if not SESSION_ID.fullmatch(sid):
            return None
        with self._lock:
            session = self._sessions.get(sid)
            if session is not None:
                self._sessions.move_to_end(sid)
        return session

    def close(self) -> None:
        with self._lock:
            sessions, self._sessions = list(self._sessions.values()), OrderedDict()
        for s in sessions:
            s.close()
