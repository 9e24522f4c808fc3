"""The viewer as a person uses it: a real headless Chromium opens the page, steps
through the trial by the URL fragment (#step=K), and the drawn state (the SVG's data
attributes) is checked against the trace at several steps; a screenshot is saved.

Chromium runs with its background services off and every host name resolving to nothing,
and each run's NetLog is checked: nothing was asked for but the page, no other host was
looked up or connected to (tests/viewer/netlog.py).

Needs Chromium (Debian's `chromium`; .ci/run installs it). Without it the test is
skipped, unless TASKSTREAM_BROWSER_TEST=required (as in CI), where it fails.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import pytest

from taskstream.cli import main
from taskstream.conveyor.render import grid_position
from taskstream.viewer import read_trace
from tests.viewer.netlog import outside_traffic, read_netlog

BROWSER = next(
    (shutil.which(b) for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)),
    None,
)
if BROWSER is None:
    if os.environ.get("TASKSTREAM_BROWSER_TEST") == "required":
        pytest.fail("no chromium on PATH (apt-get install -y chromium)", pytrace=False)
    pytest.skip("no chromium on PATH (apt-get install -y chromium)", allow_module_level=True)


# Chromium lists the Google accounts in its cookie jar at every start, and no switch stops
# that; --gaia-url aims the request at a closed port of this machine instead.
ACCOUNTS = "http://127.0.0.1:9/"
# Chromium 156.0.8078.149 asks its component updater for the on-device model's manifest
# at every start, over https and then http; --disable-component-update, the features of
# the on-device model and the policies tried (ComponentUpdatesEnabled,
# GenAILocalFoundationalModelSettings) do not stop it. The resolver rule below gives the
# name no address, so the request fails before any connection (a connection tried would
# still fail the check).
UNSTOPPABLE = (
    "https://update.googleapis.com/service/update2/json",
    "http://update.googleapis.com/service/update2/json",
)
QUIET = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-default-apps",
    "--disable-extensions",
    "--disable-breakpad",
    "--disable-domain-reliability",
    "--disable-client-side-phishing-detection",
    "--metrics-recording-only",
    "--disable-features="
    + ",".join(
        (
            "OptimizationHints",
            "MediaRouter",
            "Translate",
            "AutofillServerCommunication",
            "CertificateTransparencyComponentUpdater",
            "NetworkTimeServiceQuerying",  # asks Google for the time
            "AimServerRequestOnStartupEnabled",  # asks whether AI Mode may be offered
            "PreconnectToSearch",  # looks up the search engine ahead of use
        )
    ),
    f"--gaia-url={ACCOUNTS}",
    # every host name resolves to nothing, so whatever is left cannot leave the machine
    "--host-resolver-rules=MAP * ~NOTFOUND",
)


def chromium(tmp_path, url: str, *flags: str) -> str:
    """Chromium's output for `url` (a page's file, with a fragment), from a fresh empty
    profile; the run's NetLog must show nothing asked for but that page."""
    run = Path(tempfile.mkdtemp(prefix="chromium-", dir=tmp_path))
    profile, netlog = run / "profile", run / "netlog.json"
    profile.mkdir()
    command = [
        BROWSER,
        *QUIET,
        f"--user-data-dir={profile}",
        f"--log-net-log={netlog}",
        "--net-log-capture-mode=Everything",
        *flags,
        url,
    ]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120, check=True)
    allowed = (url.split("#")[0], ACCOUNTS + "ListAccounts")
    offences = outside_traffic(read_netlog(netlog), allowed, UNSTOPPABLE)
    assert offences == [], f"{url}: see {netlog}"
    return done.stdout


class Elements(HTMLParser):
    """Every element's tag and attributes, plus the text of #error."""

    def __init__(self) -> None:
        super().__init__()
        self.elements: list[tuple[str, dict]] = []
        self.error_text, self._in_error = "", False

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.elements.append((tag, attrs))
        self._in_error = attrs.get("id") == "error"

    def handle_data(self, data):
        if self._in_error:
            self.error_text += data

    def handle_endtag(self, tag):
        self._in_error = False

    def find(self, **wanted) -> list[dict]:
        return [
            a
            for _, a in self.elements
            if all(a.get(k.rstrip("_").replace("_", "-")) == v for k, v in wanted.items())
        ]


def drawn(tmp_path, page, step: int | str) -> Elements:
    parsed = Elements()
    parsed.feed(chromium(tmp_path, f"{page.as_uri()}#step={step}", "--dump-dom"))
    return parsed


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("viewer")
    one, trace = tmp / "one.html", tmp / "one.jsonl"
    argv = ["episode", "--allocator", "mcts", "--rollout", "heuristic", "--iterations", "300"]
    assert main(argv + ["--seed", "2", "--html", str(one), "--trace", str(trace)]) == 0
    two, trace2 = tmp / "two.html", tmp / "two.jsonl"
    argv = ["episode", "--compare", "greedy", "mcts,iterations=300", "--rollout", "heuristic"]
    assert main(argv + ["--seed", "2", "--html", str(two), "--trace", str(trace2)]) == 0
    return one, read_trace(trace), two, read_trace(trace2)


def check_board(dom: Elements, trial, k: int, index: int = 0) -> None:
    n = trial.header["config"]["n"]
    state = trial.steps[0]["state"] if k == 0 else trial.steps[k - 1]["next_state"]
    (status,) = dom.find(class_="status", data_trial=str(index))
    assert status["data-step"] == str(k)
    assert status["data-belt"] == "".join(map(str, state["belt"]))
    assert status["data-packed"] == str(state["packed"])
    assert status["data-missed"] == str(state["missed"])
    assert float(status["data-tiredness"]) == pytest.approx(state["human"]["tiredness"], abs=1e-4)
    if k:
        step = trial.steps[k - 1]
        assert status["data-robot-action"] == step["robot_action"]
        assert status["data-human-action"] == step["human_action"]
        assert float(status["data-reward"]) == pytest.approx(step["reward"], abs=1e-4)
        assert float(status["data-total"]) == pytest.approx(step["total"], abs=1e-4)
        assert status["data-events"].split() == step["events"]
    # the drawn pieces: boxes on their belt cells, each agent on its grid position
    grids = [a for t, a in dom.elements if t == "svg" and a.get("data-trial") == str(index)]
    assert grids, "no board drawn"
    boxes = {int(a["data-cell"]) for a in dom.find(class_="box")} if index == 0 else None
    if boxes is not None:
        assert boxes == {j for j, bit in enumerate(state["belt"]) if bit}
    for who in ("human", "robot"):
        agents = dom.find(data_agent=who)
        agent = agents[index]
        col, row = grid_position(state[who]["pos"], n)
        assert (agent["data-col"], agent["data-row"]) == (str(col), str(row))
        assert agent["data-pos"] == str(state[who]["pos"])
        assert agent["data-has-box"] == str(state[who]["has_box"]).lower()


def test_the_page_draws_the_trace_at_every_checked_step(pages, tmp_path):
    page, (trial,), _, _ = pages
    last = len(trial.steps)
    carrying = next(
        (s["step"] for s in trial.steps if s["next_state"]["human"]["has_box"]), last // 2
    )
    for k in sorted({0, 1, 7, carrying, last}):
        dom = drawn(tmp_path, page, k)
        check_board(dom, trial, k)
        assert not dom.find(id="error") or "hidden" in dom.find(id="error")[0]
        if k:
            assert dom.find(class_="root"), "MCTS's root table"


def test_a_step_out_of_range_is_one_line_on_the_page(pages, tmp_path):
    page = pages[0]
    dom = drawn(tmp_path, page, 99)
    (error,) = dom.find(id="error")
    assert "hidden" not in error
    assert dom.error_text == "#step=99: out of range; allowed: an integer 0 .. 30"
    check_board(dom, pages[1][0], 0)


def test_the_comparison_marks_where_the_paths_part(pages, tmp_path):
    _, _, page, (a, b) = pages
    part = next(
        k
        for k, (x, y) in enumerate(zip(a.steps, b.steps, strict=True), start=1)
        if (x["robot_action"], x["human_action"]) != (y["robot_action"], y["human_action"])
    )
    dom = drawn(tmp_path, page, part)
    (mark,) = dom.find(id="parting-mark")
    assert mark["data-step"] == str(part)
    check_board(dom, a, part, 0)
    check_board(dom, b, part, 1)


def test_a_screenshot(pages, tmp_path):
    page, (trial,), two, _ = pages
    for name, target in (("one", page), ("two", two)):
        shot = tmp_path / f"{name}.png"
        chromium(
            tmp_path,
            f"{target.as_uri()}#step=9",
            "--hide-scrollbars",
            "--window-size=1280,1100",
            f"--screenshot={shot}",
        )
        assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 20_000
