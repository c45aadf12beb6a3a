"""The on-disk dataset format (Parquet shards + object table + manifest) and its torch Dataset.

See docs/dataset_format.md. ``CageDataset`` lives in :mod:`cagelearn.data.torch_dataset` (it
imports torch, so it is not loaded here).
"""

from cagelearn.data.objects import ObjectRecord, read_object_table, write_object_table
from cagelearn.data.schema import FORMAT_VERSION, LABELLER_CODES, LabelArrays
from cagelearn.data.shards import Shard, ShardInfo, read_shard, sha256_file, write_shard
from cagelearn.data.store import (
    DatasetStore,
    Manifest,
    read_manifest,
    tool_kinds_from_json,
    tool_kinds_to_json,
    write_manifest,
)

__all__ = [
    "FORMAT_VERSION",
    "LABELLER_CODES",
    "DatasetStore",
    "LabelArrays",
    "Manifest",
    "ObjectRecord",
    "Shard",
    "ShardInfo",
    "read_manifest",
    "read_object_table",
    "read_shard",
    "sha256_file",
    "tool_kinds_from_json",
    "tool_kinds_to_json",
    "write_manifest",
    "write_object_table",
    "write_shard",
]
