"""Shared output of the benchmark scripts: a two-column table on stdout and optional JSON."""

import json

from diffprop.io.output import atomic_write_text


def report(out: dict, json_path: str | None) -> None:
    names = [f"{k}.{sub}" if isinstance(v, dict) else k
             for k, v in out.items() for sub in (v if isinstance(v, dict) else [None])]
    width = max(len(k) for k in names) + 2
    print(f"{'quantity':{width}s} value")
    for k, v in out.items():
        if isinstance(v, dict):
            for sub, val in v.items():
                print(f"{k + '.' + sub:{width}s} {val:.4g}")
            continue
        print(f"{k:{width}s} {v:.4g}" if isinstance(v, float) else f"{k:{width}s} {v}")
    if json_path:   # atomically: an interrupted run leaves the previous results whole
        atomic_write_text(json_path, json.dumps(out, indent=2))
