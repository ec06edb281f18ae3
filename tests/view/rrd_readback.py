"""Reading a recording back with Rerun's own reader: rows and timeline values per entity."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path


def read_rrd(path: Path) -> dict[str, dict[str, list[int | None]]]:
    """entity path -> {timeline name: its value in every row} (static rows: {"static": [...]}).

    Rows are ordered by step, then horizon (chunks come in no fixed order).
    """
    from rerun.chunk import RrdReader

    rows: dict[str, list[dict[str, int | None]]] = defaultdict(list)
    for chunk in RrdReader(path).stream():
        if chunk.entity_path.startswith("/__"):
            continue  # the recording's properties
        batch = chunk.to_record_batch()
        timelines = [t for t in ("step", "horizon") if t in batch.schema.names]
        if chunk.is_static:
            rows[chunk.entity_path] += [{"static": 1}] * chunk.num_rows
            continue
        columns = {t: batch.column(t).to_pylist() for t in timelines}
        for i in range(chunk.num_rows):
            rows[chunk.entity_path].append({t: columns[t][i] for t in timelines})
    out: dict[str, dict[str, list[int | None]]] = {}
    for entity, entries in rows.items():
        entries.sort(key=lambda r: (r.get("step") or 0, r.get("horizon") or 0))
        names = sorted({k for r in entries for k in r})
        out[entity.lstrip("/")] = {k: [r.get(k) for r in entries] for k in names}
    return out
