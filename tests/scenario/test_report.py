"""report.md and report.html (uar_pin.scenario.report): one description, two files; `uar simulate` writes both.

The mission's report: tests/jobs/test_mission.py; the Monte-Carlo campaign's: tests/jobs/test_mission.py too.
"""

from __future__ import annotations

import base64
import json
import re

import numpy as np

from conftest import assert_self_contained, metric_numbers
from uar_pin.cli import main
from uar_pin.scenario.figures import new_figure, save_figure
from uar_pin.scenario.report import Report, Verdict, fmt


def test_a_report_is_written_twice_from_one_description(tmp_path):
    fig = new_figure(figsize=(2, 2))
    fig.add_subplot().plot([0, 1], [1, 0])
    save_figure(fig, tmp_path / "plot.png")
    (tmp_path / "replay.html").write_text('<!DOCTYPE html><html><body><p title="a &quot;q&quot;">replay & co'
                                          '</p><script>var a = "<b>";</script></body></html>')
    rep = Report("a <title> & more", tmp_path)
    rep.heading("numbers").text("plain & simple")
    rep.table(["metric", "value"], [["rmse (m)", fmt(0.0012345678)], ["ok?", Verdict("yes", True)],
                                    ["landed", Verdict("failed", False)]])
    rep.figure("plot.png", "a plot").figure("absent.png", "not written").replay("replay.html", "the replay")
    md_path, html_path = rep.write()
    md, page = md_path.read_text(), html_path.read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plot.png", "replay.html", "report.html", "report.md"]
    assert "| rmse (m) | 0.001235 |" in md and "| ok? | yes |" in md and "| landed | **failed** |" in md
    assert "![a plot](plot.png)" in md and "absent" not in md and "[the replay](replay.html)" in md
    assert_self_contained(page)
    assert '<td class="pass">yes</td>' in page and '<td class="fail">failed</td>' in page
    assert "<title>a &lt;title&gt; &amp; more</title>" in page and "absent" not in page
    png = re.search(r'src="data:image/png;base64,([^"]+)"', page).group(1)
    assert base64.b64decode(png) == (tmp_path / "plot.png").read_bytes()
    from html.parser import HTMLParser

    class Srcdoc(HTMLParser):
        def handle_starttag(self, tag, attrs):
            if tag == "iframe":
                self.doc = dict(attrs)["srcdoc"]

    p = Srcdoc()
    p.feed(page)
    assert p.doc == (tmp_path / "replay.html").read_text()      # the replay embedded whole


def test_uar_simulate_writes_the_replay_and_both_reports(tmp_path, capsys):
    """A short scenario: replay.html, report.md, report.html with every channel's metrics.json numbers."""
    cfg = tmp_path / "s.toml"
    cfg.write_text("[sim]\nduration = 2.0\n\n[[reference.steps]]\ntime = 0.5\nchannel = \"yaw\"\nvalue = 0.2\n")
    out = tmp_path / "out"
    assert main(["simulate", str(cfg), "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    metrics = json.loads((out / "metrics.json").read_text())
    assert (out / "replay.html").stat().st_size > 500_000 and not (out / "replay.gif").exists()
    md, page = (out / "report.md").read_text(), (out / "report.html").read_text()
    assert "[3D replay](replay.html)" in md and "![position](position.png)" in md
    assert_self_contained(page)
    numbers = metric_numbers(metrics["channels"], ("rmse", "max_error", "itae", "settling_time", "overshoot"))
    assert metrics["channels"]["yaw"]["settling_time"] is not None and len(numbers) >= 3 * len(metrics["channels"])
    missing = [x for x in numbers + [metrics["saturation_fraction"]] if fmt(x) not in page]
    assert not missing, f"numbers of metrics.json not in report.html: {missing}"
    assert '<td class="pass">ok</td>' in page and page.count("data:image/png;base64,") >= 4
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "none"), "--replay", "none"]) == 0
    assert not list((tmp_path / "none").glob("replay.*")) and (tmp_path / "none" / "report.html").exists()


def test_fmt():
    assert fmt(None) == "-" and fmt(True) == "yes" and fmt(3) == "3" and fmt(np.float64(0.000123456)) == "0.0001235"
