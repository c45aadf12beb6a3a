"""``python -m data_gen``: make a labelled PC-band / PC-general dataset (Hydra entry point)."""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from data_gen.params import GenerationParams


def params_from_config(cfg: DictConfig) -> GenerationParams:
    """Turn the composed config into validated :class:`GenerationParams` (raises ValueError)."""
    method = str(cfg.method)
    labeller = OmegaConf.to_container(cfg.labeller, resolve=True) or {}
    return GenerationParams(
        name=str(cfg.dataset.name),
        mode=str(cfg.dataset.mode),
        n_objects=cfg.n_objects,
        configs_per_object=cfg.configs_per_object,
        seed=cfg.seed,
        out_dir=Path(str(cfg.out_dir)),
        method=method,
        labeller_options=dict(labeller.get(method) or {}),
        tool_diameter=float(cfg.tool_diameter),
        tool_kind_names=tuple(cfg.tool_kinds),
        n_tools=tuple(int(n) for n in cfg.n_tools),
        gamma=float(cfg.dataset.gamma),
        max_disks=cfg.max_disks,
        split=tuple(float(s) for s in cfg.split),
        mesh_fraction=float(cfg.mesh_fraction),
        mesh_slice=str(cfg.mesh_slice),
        configs_per_shard=cfg.configs_per_shard,
        boundary_children=cfg.boundary_children,
        boundary_shift=float(cfg.boundary_shift),
        boundary_turn=float(cfg.boundary_turn),
        workers=cfg.workers,
        backend=str(cfg.backend),
        ray_address=None if cfg.ray_address is None else str(cfg.ray_address),
    )


@hydra.main(version_base="1.3", config_path="../conf/data_gen", config_name="config")
def main(cfg: DictConfig) -> None:
    from data_gen.runner import DiskSpaceError, check_or_record_params, generate

    try:
        params = params_from_config(cfg)
        params.out_dir.mkdir(parents=True, exist_ok=True)
        check_or_record_params(params)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    try:
        manifest = generate(params)
    except DiskSpaceError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    n = sum(s.n_rows for s in manifest.shards)
    print(f"dataset {manifest.name}: {n} configurations in {len(manifest.shards)} shard(s) "
          f"at {params.out_dir}")


if __name__ == "__main__":
    main()
