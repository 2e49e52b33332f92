"""flatbed.campaign: rows as summary.csv holds them, metrics as metrics.json, resumable."""

import csv
import json

import numpy as np
import pytest

import flatbed

from conftest import TINY_CAMPAIGN


def test_rows_are_the_summary_csv_columns(tiny_campaign):
    rows = tiny_campaign.rows
    with open(tiny_campaign.out / "summary.csv", newline="") as f:
        table = list(csv.reader(f))
    assert list(rows) == table[0]
    n = len(table) - 1
    # 2 mismatch points × 2 noise seeds × (fault-free, the x1 fault).
    assert n == tiny_campaign.report["rows"] == tiny_campaign.report["total"] == 8
    for j, name in enumerate(table[0]):
        col = rows[name]
        assert len(col) == n
        if isinstance(col, np.ndarray) and col.dtype == np.bool_:
            assert list(col) == [r[j] == "true" for r in table[1:]]
        elif isinstance(col, np.ndarray):
            assert col.dtype == np.float64
            expected = [float(r[j]) if r[j] != "" else np.nan for r in table[1:]]
            np.testing.assert_array_equal(col, np.array(expected))
        else:
            assert col == [r[j] for r in table[1:]]
    # A string column stays strings, a flag column is bool.
    assert isinstance(rows["plant"], list)
    assert rows["detected"].dtype == np.bool_


def test_metrics_are_metrics_json(tiny_campaign):
    with open(tiny_campaign.out / "metrics.json") as f:
        assert tiny_campaign.metrics == json.load(f)


def test_to_pandas_has_one_row_per_run(tiny_campaign):
    pytest.importorskip("pandas")
    df = tiny_campaign.to_pandas()
    assert len(df) == tiny_campaign.report["rows"] == 8
    assert list(df.columns) == list(tiny_campaign.rows)


def test_resumed_campaign_skips_finished_runs_and_keeps_its_rows(tiny_campaign, tmp_path):
    before = tiny_campaign.rows
    f = tmp_path / "tiny.toml"
    f.write_text(TINY_CAMPAIGN)
    again = flatbed.campaign(f, tiny_campaign.out)
    assert again.report["executed"] == 0
    assert again.report["skipped"] == again.report["total"]
    after = again.rows
    for name, col in before.items():
        if isinstance(col, np.ndarray):
            np.testing.assert_array_equal(col, after[name])
        else:
            assert col == after[name]


def test_a_shard_runs_its_share_and_has_no_summary_until_merged(tmp_path):
    f = tmp_path / "tiny.toml"
    f.write_text(TINY_CAMPAIGN)
    c = flatbed.campaign(f, tmp_path / "out", shard="1/2", jobs=1)
    assert c.report["shard"] == [1, 2]
    assert c.report["in_shard"] == c.report["executed"] == c.report["total"] // 2
    with pytest.raises(flatbed.FlatbedError, match="merge"):
        c.rows


def test_bad_arguments_are_errors(tmp_path):
    f = tmp_path / "tiny.toml"
    f.write_text(TINY_CAMPAIGN)
    with pytest.raises(flatbed.FlatbedError, match="shard"):
        flatbed.campaign(f, tmp_path / "o1", shard="2/2")
    with pytest.raises(flatbed.FlatbedError, match="jobs"):
        flatbed.campaign(f, tmp_path / "o2", jobs=0)
    bad = tmp_path / "bad.toml"
    bad.write_text(TINY_CAMPAIGN.replace("noise_seeds = 2", "noise_seeds = 2\nnoise_sedes = 3"))
    with pytest.raises(flatbed.FlatbedError, match="noise_sedes"):
        flatbed.campaign(bad, tmp_path / "o3")
