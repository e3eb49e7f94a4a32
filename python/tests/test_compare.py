"""`xface.compare` equals `xface compare`'s metrics.csv, row for row."""

import csv

import numpy as np

import xface

DEFORMERS = ["raised-cosine", "rbf"]


def test_compare_equals_the_cli_metrics_csv(joy, xface_cli, tmp_path):
    report = tmp_path / "report"
    args = ["compare", "--fap", str(joy), "--no-video", "--sheet-size", "16", "-o", str(report)]
    for deformer in DEFORMERS:
        args += ["--deformer", deformer]
    xface_cli(*args)
    with open(report / "metrics.csv", newline="") as table:
        rows = list(csv.DictReader(table))

    face = xface.Face.open()
    found = xface.compare(face, xface.read_fap(joy), deformers=DEFORMERS)
    metrics = found.metrics
    assert list(metrics) == list(rows[0])
    assert len(rows) == len(metrics["frame"]) == 2 * 108
    for i, row in enumerate(rows):
        for column, text in row.items():
            if column == "apply_us":  # a timing
                continue
            ours = metrics[column][i]
            if column in ("deformer", "worst_region"):
                assert ours == text, f"row {i} {column}"
            else:
                assert float(ours) == float(text) or (np.isnan(ours) and text == "NaN"), f"row {i} {column}: {ours} != {text}"

    assert found.summary["reference"] == "raised-cosine"
    assert [d["label"] for d in found.summary["deformers"]] == DEFORMERS
    rbf = found.of("rbf", "diff_rms")
    assert rbf.shape == (108,) and rbf.max() > 0
    assert (found.of("raised-cosine", "diff_rms") == 0).all()


def test_compare_takes_params_and_a_reference(joy):
    face = xface.Face.open()
    take = xface.read_fap(joy)[40:44]
    found = xface.compare(face, take, ["raised-cosine", "rbf"], params={"rbf": {"support": 1.5}}, reference="rbf")
    assert found.summary["reference"] == "rbf (support: 1.5)"
    assert (found.of("rbf (support: 1.5)", "diff_rms") == 0).all()
    assert found.metrics["time"][1] == 1 / 25
