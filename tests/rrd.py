"""Reading a Rerun recording back in tests (rerun.chunk.RrdReader; see the project's Rerun notes)."""

import numpy as np
import pyarrow as pa
from rerun.chunk import RrdReader


def entity_paths(path) -> list[str]:
    return list(RrdReader(str(path)).store().schema().entity_paths())


def series(path, entity, timeline="sim_time", comp="Scalars:scalars"):
    """-> (t_seconds[N], values[N, K]); chunks concatenated and sorted by time."""
    ts, vs = [], []
    for ch in RrdReader(str(path)).stream().filter(content=entity, components=comp).to_chunks():
        if ch.is_static or timeline not in ch.timeline_names:
            continue
        rb = ch.to_record_batch()
        c = rb.column(comp)
        ok = c.is_valid()
        ts.append(rb.column(timeline).filter(ok).cast(pa.int64()).to_numpy())
        c = c.filter(ok)
        vs.append(c.flatten().to_numpy().reshape(len(c), -1))
    t, v = np.concatenate(ts) / 1e9, np.concatenate(vs)
    o = np.argsort(t, kind="stable")
    return t[o], v[o]


def text_logs(path, entity="/events") -> list[tuple[float, str]]:
    out = []
    for ch in RrdReader(str(path)).stream().filter(content=entity).to_chunks():
        if ch.is_static:
            continue
        rb = ch.to_record_batch()
        names = rb.schema.names
        col = next(n for n in names if n.endswith("TextLog:text"))
        t = rb.column("sim_time").cast(pa.int64()).to_numpy() / 1e9
        texts = rb.column(col).flatten().to_pylist()
        out += list(zip(t.tolist(), texts, strict=True))
    return sorted(out)


def blueprint_views(blueprint) -> list[tuple[str, str, list[str]]]:
    """(name, origin, contents) of every view in a blueprint, containers walked depth first."""
    out, stack = [], [blueprint.root_container]
    while stack:
        node = stack.pop()
        if hasattr(node, "origin"):
            contents = node.contents if isinstance(node.contents, list) else [node.contents]
            origin = str(node.origin)
            out.append((str(node.name), origin, [str(c).replace("$origin", origin) for c in contents]))
        else:
            stack.extend(reversed(list(node.contents)))
    return out


def matches(query: str, path: str) -> bool:
    """Whether one ``+ /a/b/**`` or ``/a/b`` view-contents rule includes ``path`` (no exclusions used here)."""
    rule = query.removeprefix("+").strip()
    if rule.endswith("/**"):
        root = rule[:-3]
        return path == root or path.startswith(root.rstrip("/") + "/")
    return path == rule
