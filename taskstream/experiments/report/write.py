"""write_report: the report's sections in order, rendered once as Markdown and once as
HTML from the same blocks, so that the two always say the same thing."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..document import Block, render_html, render_markdown
from ..hidden_report import hidden_blocks
from .cells import cells_of
from .exact import exact_blocks, exact_published_blocks
from .figures import figure_blocks
from .paper import paper_table_blocks
from .published import published_blocks
from .ranking_section import ranking_blocks, ranking_of
from .reproduction import reproduction_blocks
from .settings import settings_blocks
from .summary import paired_blocks, summary_blocks
from .teams import team_blocks
from .watch import viewer_blocks


@dataclass(frozen=True)
class ReportFiles:
    markdown: Path
    html: Path
    figures: tuple[Path, ...]


def write_report(
    rows: list[dict],
    out_dir: str | Path,
    *,
    title: str | None = None,
    exact: dict[str, dict] | None = None,
    viewers: bool = True,
    baseline: str | None = None,
) -> ReportFiles:
    """Write report.md, report.html and the figures of one experiment's rows.

    `exact`: scenario -> `taskstream.exact.exact_values` dict, for the optimality gaps.
    `viewers`: replay each cell's best, median and worst trial into viewers/*.html.
    `baseline`: the scenario the ranking across scenarios compares with (default: the
    one named "baseline", else the first).
    """
    if not rows:
        raise ValueError("report: no trials to report; run the experiment first")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    experiments = sorted({r["experiment"] for r in rows})
    title = title or f"Experiment {', '.join(experiments)}"
    cells = cells_of(rows)
    ranking = ranking_of(cells, baseline)
    exact = exact or {}
    hidden_exact = {k: v for k, v in exact.items() if "pomdp_value" in v}
    exact = {k: v for k, v in exact.items() if k not in hidden_exact}
    versions = sorted({r["version"] or "?" for r in rows})
    blocks = [
        Block("h1", title),
        Block(
            "p",
            f"{len(rows)} trials in {len(cells)} (scenario, allocator) cells; taskstream "
            f"{', '.join(versions)}; {sum(r['wall_seconds'] or 0 for r in rows):.1f} s of "
            "trial wall time in all.",
        ),
    ]
    blocks += reproduction_blocks(cells, exact)
    if any(c.paper for c in cells) or not any(c.published for c in cells):
        blocks += paper_table_blocks(cells)
    blocks += published_blocks(cells)
    blocks += exact_published_blocks(cells, exact)
    blocks += exact_blocks(cells, exact)
    blocks += summary_blocks(cells)
    team, team_figures = team_blocks(cells, out)
    blocks += team
    if viewers:
        blocks += viewer_blocks(cells, out)
    blocks += paired_blocks(cells)
    hidden, figures = hidden_blocks(cells, out, hidden_exact)
    blocks += hidden
    blocks += ranking_blocks(ranking)
    drawn, paths = figure_blocks(cells, ranking, out)
    blocks += drawn
    figures += paths + team_figures
    blocks += settings_blocks(cells)

    md = out / "report.md"
    md.write_text(render_markdown(blocks), encoding="utf-8")
    page = out / "report.html"
    page.write_text(render_html(blocks, title), encoding="utf-8")
    return ReportFiles(md, page, tuple(figures))
