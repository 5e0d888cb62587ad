"""Self-contained HTML report: escaping, embedded figures, and (where Chromium exists) a real render."""

from __future__ import annotations

from html.parser import HTMLParser

import numpy as np
import pytest

from ofrf.report.html import Section, render_report, write_report

from ..conftest import render_in_browser


class _Tags(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.tags: dict[str, int] = {}
        self.srcs: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags[tag] = self.tags.get(tag, 0) + 1
        if tag in ("img", "script", "link"):
            self.srcs += [v for k, v in attrs if k in ("src", "href")]


def _figure(path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot(np.arange(10), np.arange(10) ** 2)
    fig.savefig(path)
    plt.close(fig)
    return path


def test_report_is_self_contained_and_escaped(tmp_path):
    fig = _figure(tmp_path / "curve.png")
    out = write_report(tmp_path / "report.html", "T <1>", [
        Section("Tables", rows=[{"value": 1.5, "verdict": "reproduced"}, {"value": 2, "verdict": "differs <x>"}],
                warnings=["unstable & diverging"], figures=[fig], code=[("study.toml", "a = '<b>'")]),
    ])
    text = out.read_text()
    p = _Tags()
    p.feed(text)
    assert p.tags["table"] == 1 and p.tags["img"] == 1 and p.tags["details"] == 1
    assert all(s.startswith("data:image/png;base64,") for s in p.srcs)  # nothing fetched from outside
    assert "T &lt;1&gt;" in text and "differs &lt;x&gt;" in text and "unstable &amp; diverging" in text
    assert not (tmp_path / "report.html.part").exists()


def test_render_without_sections():
    assert render_report("Empty", []).startswith("<!DOCTYPE html>")


@pytest.mark.slow
def test_reproduce_thesis_report(tmp_path):
    from ofrf.studies.reproduce import reproduce_thesis

    res = reproduce_thesis(tmp_path)
    assert res["verdicts"].get("reproduced", 0) >= 25 and "differs beyond tolerance" not in res["verdicts"]
    p = _Tags()
    p.feed((tmp_path / "report.html").read_text())
    assert p.tags["table"] >= 6 and p.tags["img"] >= 5
    shot = tmp_path / "shot.png"
    dom = render_in_browser(tmp_path / "report.html", shot)
    assert "Thesis" in dom and dom.count("<table") >= 6
    import matplotlib.image as mpimg

    img = mpimg.imread(shot)
    assert float(np.std(img[..., :3])) > 0.02  # not blank
