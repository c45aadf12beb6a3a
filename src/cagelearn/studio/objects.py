"""Objects for the studio: uploads, the shipped dataset's objects and the named shapes.

Each becomes an :class:`~cagelearn.planning.inputs.ObjectQuery` (workspace units). An upload is
written under a name the server chooses (only its suffix comes from the request) inside the
session's folder and read by :func:`~cagelearn.planning.inputs.read_query`, as the query CLI
reads it; a ``proposals.json`` upload is a document to show again, not an object file.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from cagelearn.data.store import DatasetStore
from cagelearn.disks import approximate_by_disks
from cagelearn.geometry import as_disks
from cagelearn.planning.inputs import IMAGE_SUFFIXES, MESH_SUFFIXES, ObjectQuery, read_query
from cagelearn.planning.schema import validate_proposals
from cagelearn.shapes import NAMED_SHAPES, named_shape

UPLOAD_SUFFIXES = (*IMAGE_SUFFIXES, *MESH_SUFFIXES, ".json", ".npy")


class BadInput(ValueError):
    """An upload or request the studio refuses; the message is shown in the page."""


@dataclass(frozen=True)
class LoadedObject:
    """An object and, for a ``proposals.json`` upload, the document it came with."""

    query: ObjectQuery
    document: dict[str, Any] | None = None


def display_name(filename: str) -> str:
    """The upload's name as shown (its last path part, printable, at most 80 characters)."""
    name = re.split(r"[\\/]", filename or "")[-1]
    name = "".join(c for c in name if c.isprintable())[:80]
    return name or "upload"


def upload_suffix(filename: str) -> str:
    """The upload's suffix, lower case; ``BadInput`` for one the CLI does not read."""
    suffix = Path(display_name(filename)).suffix.lower()
    if suffix not in UPLOAD_SUFFIXES:
        raise BadInput(f"{display_name(filename)!r}: unknown file type {suffix or '(none)'!r}; "
                       f"expected one of {', '.join(UPLOAD_SUFFIXES)}")
    return suffix


def read_upload(data: bytes, filename: str, path: Path) -> LoadedObject:
    """The object in the upload ``data`` named ``filename`` by the browser, written to ``path``
    (chosen by the server, ending in the upload's suffix); ``BadInput`` naming the upload for
    an empty or unreadable file, one in several pieces, a mesh without a valid slice."""
    name = display_name(filename)
    if not data:
        raise BadInput(f"{name!r} is empty")
    if path.suffix == ".json":
        document = _proposals_document(data, name)
        if document is not None:
            return LoadedObject(document_query(document, name), document)
    path.write_bytes(data)
    try:
        query = read_query(path)
    except ValueError as error:
        message = str(error).replace(repr(str(path)), repr(name)).replace(str(path), name)
        raise BadInput(message if name in message else f"{name!r}: {message}") from None
    except Exception as error:  # a reader's own failure (OpenCV, trimesh, ...): still bad input
        raise BadInput(f"cannot read {name!r}: {type(error).__name__}: {error}") from None
    return LoadedObject(replace(query, path=name))


def _proposals_document(data: bytes, name: str) -> dict[str, Any] | None:
    """The planner document in a JSON upload (validated), or None for an object file."""
    try:
        content = json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None  # read_query says why
    if not (isinstance(content, dict) and "proposals" in content and "object_disks" in content):
        return None
    try:
        validate_proposals(content)
    except ValueError as error:
        raise BadInput(f"{name!r}: {error}") from None
    return content


def document_query(document: dict[str, Any], name: str) -> ObjectQuery:
    """The object of a validated ``proposals.json`` (its disks, a_e and input frame)."""
    disks = as_disks(np.asarray(document["object_disks"], dtype=np.float64), name)
    frame = document["input_frame"]
    return ObjectQuery(str(document.get("query", name)), "disks", disks, float(document["a_e"]),
                       float(frame["scale"]), tuple(frame["input_origin"]))


def shipped_objects(store: DatasetStore) -> list[dict[str, Any]]:
    """The dataset's objects as the page lists them: index, id, family and split."""
    return [{"index": r.index, "id": r.id, "family": r.family, "split": r.split}
            for r in store.objects]


def shipped_query(store: DatasetStore, index: int) -> ObjectQuery:
    """Dataset object ``index`` at its identity pose (its own disks and a_e)."""
    found = [r for r in store.objects if r.index == index]
    if not found:
        raise BadInput(f"the dataset has no object {index}")
    record = found[0]
    return ObjectQuery(f"dataset:{store.root.name}/{record.id}", "disks", record.disks,
                       float(record.a_e), 1.0, (0.0, 0.0))


def named_query(name: str) -> ObjectQuery:
    """The named shape ``name`` (:data:`cagelearn.shapes.NAMED_SHAPES`), seed 0, by disks."""
    if name not in NAMED_SHAPES:
        raise BadInput(f"unknown shape {name!r}; known: {', '.join(NAMED_SHAPES)}")
    record = named_shape(name)
    approximation = approximate_by_disks(record.polygon)
    return ObjectQuery(f"named:{name}", "polygon", approximation.disks,
                       float(approximation.a_e), 1.0, (0.0, 0.0))
