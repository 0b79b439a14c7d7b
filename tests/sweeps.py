"""Fake sweep directories for the thesis-report tests: what `granpois sweep` and `granpois bin` leave, without runs."""

import csv

from granpois.analysis import output


def fake_sweep(root, points, keys):
    """A sweep directory as `granpois sweep` writes it (sweep.toml, index.csv) with, per point, a
    summary.toml holding the given flat numbers (flow and wall values) — no runs."""
    root.mkdir(parents=True, exist_ok=True)
    (root / "sweep.toml").write_text(output.toml_text({"keys": list(keys), "analyses": {"bin": ""}}))
    with open(root / "index.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["index", "name", *keys, "config_hash"])
        for i, (values, summary) in enumerate(points):
            name = "_".join(f"{k}={values[k]:g}" if isinstance(values[k], (int, float)) else f"{k}={values[k]}"
                            for k in keys)
            w.writerow([i, name, *(values[k] for k in keys), "x"])
            if summary is None:
                continue
            (root / name).mkdir()
            doc = {"flow": {}, "walls": {}}
            for k, v in summary.items():
                if k == "warnings":
                    doc["warnings"] = v
                    continue
                wall, _, field = k.rpartition(".")
                (doc["walls"].setdefault(wall, {}) if wall else doc["flow"])[field] = v
            (root / name / "summary.toml").write_text(output.toml_text(doc))
    return root
