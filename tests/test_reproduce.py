"""`pusupu reproduce --quick` and `pusupu bench --quick --json`."""

from __future__ import annotations

import json
import math
import re
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

import pusupu.report.document as document
import pusupu.report.figure_set as figure_set
import pusupu.studies.reproduction as reproduction
from pusupu.cli import main
from pusupu.description.urdf import robot_fingerprint
from pusupu.io import loads, read_manifest, sha256

SECTIONS = ("Findings", "Contents", "Glossary", "1. Trajectory and theoretical forces",
            "2. T–S fuzzy identification",
            "3. Force/position hybrid control", "4. Delay and Smith predictor", "5. Animation",
            "6. Workspace, conditioning and forces", "7. Where the paper's claim holds",
            "8. Why redundant actuation needs force control", "9. Identified models in the loop",
            "10. Which explanation of Table 1 survives",
            "Wall time per stage")


#: (stage, study) as the quick reproduction handed them to its on_stage hook.
HANDED: list = []


@pytest.fixture(scope="module")
def quick_rep():
    """One quick reproduction, computed once; the CLI runs below present it."""
    HANDED.clear()
    return reproduction.reproduce(quick=True, on_stage=lambda *a: HANDED.append(a))


def test_on_stage_gets_every_stage_with_its_study_once_in_order(quick_rep):
    """The hook sees each stage of STAGES once, in order, with the study the result keeps."""
    assert [name for name, _ in HANDED] == list(reproduction.STAGES)
    kept = {"trajectory and dynamics": quick_rep.dynamics, "MuJoCo cross-check": quick_rep.mujoco,
            "identification": quick_rep.identification, "controllers": quick_rep.controllers,
            "delay and Smith": quick_rep.smith, "workspace": quick_rep.workspace,
            "claim map": quick_rep.claim, "redundancy": quick_rep.redundancy,
            "identification in the loop": quick_rep.in_loop}
    assert all(study is kept[name] for name, study in HANDED)


@pytest.fixture
def cached(monkeypatch, quick_rep):
    """`pusupu reproduce` presenting the cached reproduction instead of recomputing it."""
    monkeypatch.setattr(reproduction, "reproduce", lambda *a, **k: quick_rep)


@pytest.fixture
def without_figures(monkeypatch):
    """The report's sections without their figures (~5 s of PNG rendering per report).

    For the tests of the output folder (refusal, --force, an interrupted write), whose subject
    is which files are replaced and when, not what the figures show.
    """
    monkeypatch.setattr(figure_set, "GROUPS", {})
    monkeypatch.setattr(document, "_sections", lambda rep, out: [])
    monkeypatch.setattr(document, "_workspace_section", lambda rep, out: ("6. Workspace", "-"))
    monkeypatch.setattr(document, "_claim_section", lambda rep, out: ("Claim map", "-"))
    monkeypatch.setattr(document, "_redundancy_section", lambda rep, out: ("Redundancy", "-"))


#: (figure, file) of every figure the quick report drew, kept by :func:`quick_report`.
DRAWN: list = []


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory, quick_rep):
    """The quick reproduction's report, written once by the CLI; its figures kept in DRAWN."""
    import pusupu.report.plots as plots
    import pusupu.report.workspace_plots as workspace_plots

    out = tmp_path_factory.mktemp("repro") / "report"
    finish = plots._finish

    def keep(fig, path, return_figure):
        DRAWN.append((fig, path))
        return finish(fig, path, return_figure)

    DRAWN.clear()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(reproduction, "reproduce", lambda *a, **k: quick_rep)
        mp.setattr(plots, "_finish", keep)
        mp.setattr(workspace_plots, "_finish", keep)
        mp.setattr(figure_set, "RENDER_PROCESSES", 1)  # drawn here, so that DRAWN sees them
        assert main(["reproduce", "--quick", "--out", str(out)]) == 0
    return out


def test_figures_drawn_in_processes_are_the_same_files(quick_rep, quick_report, tmp_path,
                                                      monkeypatch):
    """Figures drawn on two forked processes are byte for byte those drawn in-process."""
    monkeypatch.setattr(figure_set, "GROUPS", {g: figure_set.GROUPS[g]
                                               for g in ("claim", "redundancy", "trajectory")})
    monkeypatch.setattr(figure_set, "RENDER_PROCESSES", 2)
    drawn = figure_set.render_figures(quick_rep, tmp_path)
    assert drawn.keys() == figure_set.GROUPS.keys()
    for group, paths in drawn.items():
        assert paths == figure_set.drawn(tmp_path, figure_set.GROUPS[group][2])
        for p in paths:
            assert p.read_bytes() == (quick_report / p.name).read_bytes(), p.name


def test_figures_drawn_beside_the_stages_are_the_same_files(quick_rep, quick_report, tmp_path,
                                                           monkeypatch):
    """The on_stage hook's forked children write the in-process figures byte for byte.

    Each stage's study draws its own groups (and the controllers stage the animation) while
    the parent goes on; a stage without figures starts nothing.
    """
    from pusupu.report.stage_figures import STAGE_GROUPS, StageFigures

    monkeypatch.setattr(figure_set, "RENDER_PROCESSES", 2)
    studies = {"controllers": quick_rep.controllers, "claim map": quick_rep.claim,
               "redundancy": quick_rep.redundancy, "identification in the loop": None}
    with StageFigures(quick_rep.robot, tmp_path, True, "run-id") as early:
        assert early.enabled
        for stage, study in studies.items():
            early(stage, study)
        assert early.groups == ("comparison", "claim", "redundancy") and early.animating
        drawn = early.wait()
        info, wall = early.animation()
    assert set(drawn) == {g for s in studies for g in STAGE_GROUPS.get(s, ())}
    for group, paths in drawn.items():
        assert paths == figure_set.drawn(tmp_path, figure_set.GROUPS[group][2])
        for p in paths:
            assert p.read_bytes() == (quick_report / p.name).read_bytes(), p.name
    shown = json.loads((quick_report / "results.json").read_text())["animation"]
    assert (Path(info.path), info.frames) == (tmp_path / "animation.html", shown["frames"])
    assert wall > 0.0


def test_a_failing_stage_figure_child_fails_the_report(quick_rep, tmp_path, monkeypatch):
    """A child's error comes back as a RuntimeError carrying its traceback."""
    from pusupu.report.stage_figures import StageFigures

    def broken(study, out):
        raise ValueError("no such axis")

    monkeypatch.setattr(figure_set, "RENDER_PROCESSES", 2)
    monkeypatch.setitem(figure_set.GROUPS, "claim", (broken, *figure_set.GROUPS["claim"][1:]))
    with StageFigures(quick_rep.robot, tmp_path, True, "run-id") as early:
        early("claim map", quick_rep.claim)
        with pytest.raises(RuntimeError, match="no such axis"):
            early.wait()


def _numbers(obj):
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _numbers(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _numbers(v)
    elif isinstance(obj, float):
        yield obj


def test_report_has_every_section(quick_report):
    """report.md has every stage's section, with figures present on disk."""
    md = (quick_report / "report.md").read_text()
    for s in SECTIONS:
        assert f"## {s}" in md, s
    for img in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md):
        assert (quick_report / img).stat().st_size > 1000, img
    html = (quick_report / "index.html").read_text()
    assert html.count("data:image/png;base64,") >= 7 and "<table>" in html
    assert (quick_report / "animation.html").stat().st_size > 100_000


def test_results_json_round_trips_with_finite_numbers(quick_report):
    """The results.json file round-trips and every number is finite (NaN only if unstable)."""
    text = (quick_report / "results.json").read_text()
    data = loads(text)
    assert json.loads(json.dumps(data)) == data
    assert set(data) >= {"dynamics", "identification", "controllers", "delay", "animation",
                         "workspace", "machine", "stage_wall_s", "total_wall_s"}
    stable = [p for p in data["delay"]["robustness"] if p["stable"]]
    assert all(all(math.isfinite(e) for e in p["E"]) for p in stable)
    assert all(p["E"] is None for p in data["delay"]["robustness"] if not p["stable"])
    data["delay"].pop("robustness")
    assert all(math.isfinite(x) for x in _numbers(data))
    assert len(data["controllers"]["table1"]["E_T"]) == 6


def test_table1_is_that_of_the_saved_runs(quick_report):
    """Table 1 (results.json, report.md): E from each saved run's arrays, Q_P and gain from E."""
    md = (quick_report / "report.md").read_text()
    table = json.loads((quick_report / "results.json").read_text())["controllers"]["table1"]
    e = {}
    for c in ("fuzzy-pi", "force-pi"):
        with np.load(quick_report / f"{c}.npz", allow_pickle=False) as z:
            e[c] = np.abs(z["forces_actual"] - z["forces_theory"]).mean(axis=0)
    q = np.abs(e["fuzzy-pi"] - e["force-pi"]) / e["force-pi"]
    np.testing.assert_allclose(table["E_T"], e["fuzzy-pi"], rtol=1e-12)
    np.testing.assert_allclose(table["E_P"], e["force-pi"], rtol=1e-12)
    np.testing.assert_allclose(table["Q_P"], q, rtol=1e-12)
    gain = (e["force-pi"] - e["fuzzy-pi"]) / e["force-pi"]  # signed in the report's table
    rows = [line for line in md.splitlines() if re.match(r"\| [1-6] \| ", line)]
    for i in range(6):
        assert rows[i].startswith(f"| {i + 1} | {e['fuzzy-pi'][i]:.3f} | {e['force-pi'][i]:.3f} "
                                  f"| {100 * gain[i]:+.1f} | "), rows[i]


def test_bench_quick_json_has_every_key_and_its_ratios_are_those_of_its_parts(capsys):
    """`bench --quick --json`: every documented key finite; each ratio is its parts' quotient."""
    assert main(["bench", "--quick", "--json"]) == 0
    data = loads(capsys.readouterr().out)
    keys = ("kane_us_per_sample", "pin_id_us_per_sample", "rnea_us", "kane_over_rnea",
            "sim_wall_s", "sim_realtime_factor", "sim_over_floor", "identify_fit_s",
            "predict_us", "constraint_dynamics_us", "mujoco_step_us", "mujoco_bare_step_us",
            "sim_over_mujoco", "core_step_us", "core_fuzzy_step_us", "core_over_floor",
            "core_fuzzy_over_force", "sim_core_realtime_factor", "kane_core_us_per_sample",
            "kane_core_over_rnea", "rnea_core_us", "core_errored_over_nominal",
            "core_saturation_over_nominal", "core_compliance_over_nominal",
            "core_wrench_over_nominal", "core_saturating_over_free", "fit_physics_ms",
            "fit_lpv_ms", "fit_ts_ms", "kane_id_floor_ms", "fit_physics_over_kane",
            "simulate_many_speedup_1thread", "simulate_many_speedup_2threads", "core_build_s",
            "core_convert_s", "core_loop_s", "core_build_share", "minimal_step_us",
            "minimal_over_core", "minimal_over_mujoco_bare", "minimal_rk4_over_euler",
            "minimal_vs_pinocchio_slider_m", "minimal_vs_pinocchio_force_n",
            "minimal_sim_wall_s", "sim_minimal_realtime_factor")
    for k in keys:
        assert k in data and math.isfinite(data[k]) and data[k] > 0.0, k
    ratios = {"kane_over_rnea": ("kane_us_per_sample", "rnea_us"),
              "kane_core_over_rnea": ("kane_core_us_per_sample", "rnea_us"),
              "core_fuzzy_over_force": ("core_fuzzy_step_us", "core_step_us"),
              "sim_over_mujoco": ("sim_1s_us_per_step", "mujoco_step_us"),
              "fit_physics_over_kane": ("fit_physics_ms", "kane_id_floor_ms"),
              "fit_lpv_over_kane": ("fit_lpv_ms", "kane_id_floor_ms")}
    for k, (num, den) in ratios.items():
        assert data[k] == pytest.approx(data[num] / data[den], rel=1e-12), k


def test_results_json_is_strict_json_with_a_complete_manifest(quick_report, robot):
    """results.json parses as strict JSON; its manifest lists every other file, hashes intact."""
    data = loads((quick_report / "results.json").read_bytes())
    m = read_manifest(quick_report)
    assert m is not None and m.completed and m.command == "reproduce"
    assert data["manifest"]["run_id"] in (quick_report / "report.md").read_text()
    files = {p.name for p in quick_report.iterdir()} - {"results.json"}
    assert set(m.files) == files and all(sha256(quick_report / n) == h
                                         for n, h in m.files.items())
    assert m.robot_fingerprint == robot_fingerprint(robot)


def test_interrupted_reproduce_leaves_the_older_report_whole(quick_report, cached, capsys,
                                                             monkeypatch, without_figures):
    """Ctrl-C while writing a new report: exit 130, the older report unchanged, no leftovers."""
    before = {p.name: p.read_bytes() for p in quick_report.iterdir()}

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    # After the figures, models, results and report.md of the new run are written.
    monkeypatch.setattr(document, "report_html", interrupt)
    assert main(["reproduce", "--quick", "--out", str(quick_report)]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in quick_report.iterdir()} == before
    assert not [p for p in quick_report.parent.iterdir() if p.name.startswith(".")]


def test_reproduce_keeps_a_users_report_unless_forced(tmp_path, cached, capsys,
                                                      without_figures):
    """A user's own index.html in the folder: refused before computing; --force replaces it."""
    out = tmp_path / "mine"
    out.mkdir()
    (out / "index.html").write_text("my page")
    (out / "notes.txt").write_text("my notes")
    assert main(["reproduce", "--quick", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "index.html" in err and "--force" in err
    assert (out / "index.html").read_text() == "my page"
    assert main(["reproduce", "--quick", "--out", str(out), "--force", "--json"]) == 0
    printed = loads(capsys.readouterr().out)
    assert printed["manifest"]["completed"] and "index.html" in printed["manifest"]["files"]
    assert (out / "notes.txt").read_text() == "my notes"
    assert (out / "index.html").read_text() != "my page"


def test_workspace_section_sentences_come_from_results_json(quick_report):
    """The report's workspace section prints the two sentences stored in results.json."""
    md = (quick_report / "report.md").read_text()
    ws = json.loads((quick_report / "results.json").read_text())["workspace"]
    assert len(ws["sentences"]) == 2
    for sentence in ws["sentences"]:
        assert sentence in md
    assert f"{ws['layouts']['ours']['volume']['volume_L']:.1f} L" in md


# ----------------------------------------------------------------------------- presentation
def _md_cells(row: str) -> list[str]:
    """The cells of a GFM table row: split at each '|' not escaped by a backslash."""
    inner = row.strip()
    inner = inner[1:] if inner.startswith("|") else inner
    inner = inner[:-1] if inner.endswith("|") and not inner.endswith("\\|") else inner
    return re.split(r"(?<!\\)\|", inner)


def _md_tables(md: str) -> list[list[str]]:
    """Each Markdown table of ``md`` as its rows (header, delimiter, body)."""
    tables, current = [], []
    for line in md.splitlines():
        if line.startswith("|"):
            current.append(line)
        elif current:
            tables.append(current)
            current = []
    return tables + ([current] if current else [])


class _HTMLTables(HTMLParser):
    """Per table of an HTML page: the cell count of each row, and whether it is a header row."""

    def __init__(self):
        super().__init__()
        self.tables: list[list[tuple[bool, int]]] = []
        self.figures: list[dict] = []
        self._row: list[str] | None = None
        self._in_caption = False

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._row.append(tag)
        elif tag == "figure":
            self.figures.append({"img": None, "caption": ""})
        elif tag == "img" and self.figures:
            self.figures[-1]["img"] = dict(attrs)
        elif tag == "figcaption":
            self._in_caption = True

    def handle_endtag(self, tag):
        if tag == "tr" and self._row is not None:
            self.tables[-1].append((self._row[0] == "th", len(self._row)))
            self._row = None
        elif tag == "figcaption":
            self._in_caption = False

    def handle_data(self, data):
        if self._in_caption:
            self.figures[-1]["caption"] += data


def test_every_table_is_well_formed_in_markdown_and_html(quick_report):
    """Each table row has its header's cell count, in report.md and in index.html alike."""
    md = (quick_report / "report.md").read_text()
    md_tables = _md_tables(md)
    assert len(md_tables) >= 8
    for rows in md_tables:
        width = len(_md_cells(rows[0]))
        assert re.fullmatch(r"\|(\s*:?-+:?\s*\|)+", rows[1].strip()), rows[1]
        bad = [r for r in rows[1:] if len(_md_cells(r)) != width]
        assert bad == [], f"rows of another width than the header {rows[0]!r}: {bad}"
    page = _HTMLTables()
    page.feed((quick_report / "index.html").read_text())
    assert len(page.tables) == len(md_tables)
    for rows, md_rows in zip(page.tables, md_tables, strict=True):
        head, *body = rows
        assert head == (True, len(_md_cells(md_rows[0])))
        assert body and all(not is_head and n == head[1] for is_head, n in body), md_rows[0]


def test_findings_are_a_list_figures_have_captions_and_docs_are_links(quick_report):
    """Findings are <li>; every figure has a distinct caption; docs/*.md link to pages here."""
    html = (quick_report / "index.html").read_text()
    findings = html.split('<h2 id="findings">Findings</h2>', 1)[1].split("<h2", 1)[0]
    assert findings.count("<li>") == 7 and "* " not in findings  # incl. "Why ... force control"
    page = _HTMLTables()
    page.feed(html)
    pngs = sorted(p.name for p in quick_report.glob("*.png"))
    assert sorted(f["img"]["data-file"] for f in page.figures) == pngs
    captions = [f["caption"].strip() for f in page.figures]
    assert all(len(c) > 30 for c in captions) and len(set(captions)) == len(captions)
    links = re.findall(r'<a href="([^"]+)">docs/([a-z_]+)\.md</a>', html)
    assert {name for _, name in links} >= {"assumptions", "identification", "results",
                                            "workspace"}
    for href, name in links:
        assert href == f"docs_{name}.html" and (quick_report / href).is_file(), href
    md = (quick_report / "report.md").read_text()
    assert not re.search(r"(?<![\[/])docs/[a-z_]+\.md(?![\]])", md), "a bare docs/ mention"


def test_findings_give_this_runs_numbers(quick_report):
    """The findings state this run's Table 1 count, slider error and section-8 ratio."""
    md = (quick_report / "report.md").read_text()
    findings = md.split("## Findings", 1)[1].split("## ", 1)[0]
    data = json.loads((quick_report / "results.json").read_text())
    better = sum(x > 0 for x in data["controllers"]["table1"]["signed_improvement"])
    assert f"in {better} of 6 branches" in findings or (better == 6 and "holds here" in findings)
    runs = data["controllers"]["runs"].values()
    assert f"**Slider error {1e3 * max(r['max_position_error_m'] for r in runs):.2f} mm**" in (
        findings)
    assert "v / K_p" in findings and "(paper: all 6)" in findings


def test_figures_and_tables_are_numbered_in_order(quick_report):
    """Every figure's caption and every table's title carry consecutive numbers, 1 first."""
    md = (quick_report / "report.md").read_text()
    figures = [int(n) for n in re.findall(r"^\*\*Figure (\d+)\.\*\* \*", md, re.M)]
    assert figures == list(range(1, len(list(quick_report.glob("*.png"))) + 1))
    titles = [int(n) for n in re.findall(r"^\*\*Table (\d+)\.\*\* ", md, re.M)]
    assert titles == list(range(1, len(_md_tables(md)) + 1))
    assert "[[" not in md  # every number mark resolved
    stages = _md_tables(md.split("## Wall time per stage", 1)[1])[0]
    assert any(row.startswith("| report |") for row in stages)


def test_every_image_has_a_descriptive_alt_text(quick_report):
    """Each image's alt text describes the figure in words, never by its file name."""
    page = _HTMLTables()
    page.feed((quick_report / "index.html").read_text())
    for f in page.figures:
        alt, file = f["img"]["alt"], f["img"]["data-file"]
        assert len(alt.split()) >= 6 and Path(file).stem not in alt and ".png" not in alt, alt


def test_report_folder_is_self_contained(quick_report):
    """Every relative link of index.html and of each docs page names a file of the folder."""
    pages = [quick_report / "index.html", *sorted(quick_report.glob("docs_*.html"))]
    assert len(pages) == 1 + len(list((Path(__file__).parents[1] / "docs").glob("*.md")))
    for page in pages:
        html = page.read_text()
        for href in re.findall(r'href="([^"]+)"', html):
            if href.startswith(("http://", "https://", "#", "data:")):
                continue
            target = href.split("#", 1)[0]
            assert "/" not in target and (quick_report / target).is_file(), (page.name, href)
        for anchor in re.findall(r'href="#([^"]+)"', html):
            assert f'id="{anchor}"' in html, (page.name, anchor)


def test_table1_improvements_are_signed(quick_report):
    """Table 1's improvement column is (E_P - E_T) / E_P with its sign, from results.json."""
    md = (quick_report / "report.md").read_text()
    t1 = json.loads((quick_report / "results.json").read_text())["controllers"]["table1"]
    rows = [r for r in md.splitlines() if re.match(r"\| [1-6] \| ", r)][:6]
    for i, row in enumerate(rows):
        cells = [c.strip() for c in _md_cells(row)]
        expected = 100 * (t1["E_P"][i] - t1["E_T"][i]) / t1["E_P"][i]
        assert cells[3] == f"{expected:+.1f}", row


def test_every_report_figure_is_readable(quick_report):
    """Every figure of a report fits the page 1:1, with >= MIN_FONT_PT text and free legends."""
    from readability import readability_problems

    assert len(DRAWN) == len(list(quick_report.glob("*.png")))
    problems = [p for fig, path in DRAWN for p in readability_problems(fig, Path(path).name)]
    assert not problems, "\n".join(problems)


PAGE_JS = """
const body = document.body.getBoundingClientRect();
return {body: body.width,
        images: [...document.querySelectorAll("figure img")].map(i => ({
            file: i.dataset.file, natural: i.naturalWidth, shown: i.getBoundingClientRect().width,
            right: i.getBoundingClientRect().right, alt: i.alt})),
        tables: [...document.querySelectorAll("table")].map(t => ({
            right: t.getBoundingClientRect().right, width: t.scrollWidth})),
        toc: [...document.querySelectorAll("a[href^='#']")].map(
            a => [a.getAttribute("href"), !!document.getElementById(a.hash.slice(1))]),
        firstH2: document.querySelector("h2").textContent,
        height: document.documentElement.scrollHeight,
        viewport: [window.innerWidth, window.innerHeight]};
"""


def _page_in_chromium(folder: Path, profile: Path) -> tuple[dict, list[str], dict]:
    """PAGE_JS and the console errors of ``folder``'s index.html, and its first docs page."""
    from test_viewer import set_viewport, start_chromium

    driver = start_chromium(profile, page_load_strategy="normal")
    try:
        set_viewport(driver)
        driver.get((folder / "index.html").resolve().as_uri())
        page = driver.execute_script(PAGE_JS)
        errors = [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        driver.find_element("css selector", "a[href^='docs_']").click()
        doc = driver.execute_script("return {url: location.href, h1: document.querySelector("
                                    "'h1') && document.querySelector('h1').textContent};")
    finally:
        driver.quit()
    return page, errors, doc


@pytest.mark.browser
def test_report_page_in_the_browser(quick_report, tmp_path):
    """At a 1400x900 viewport every figure is drawn 1:1 and every table fits; TOC links resolve."""
    page, errors, doc = _page_in_chromium(quick_report, tmp_path / "chromium")
    assert page["viewport"] == [1400, 900]
    assert page["firstH2"] == "Findings"
    assert len(page["images"]) == len(list(quick_report.glob("*.png")))
    for img in page["images"]:
        assert img["natural"] > 0 and img["shown"] == pytest.approx(img["natural"], abs=1), img
        assert img["right"] <= page["viewport"][0], img
        assert img["alt"] and Path(img["file"]).stem not in img["alt"], img
    for table in page["tables"]:
        assert table["right"] <= page["viewport"][0] and table["width"] <= page["body"] + 1, table
    assert len(page["toc"]) >= 11 and all(ok for _, ok in page["toc"]), page["toc"]
    assert doc["url"].startswith(quick_report.resolve().as_uri()) and doc["h1"], doc
    assert errors == []


@pytest.mark.browser
def test_moved_report_folder_renders(quick_report, tmp_path):
    """A copy of the report folder elsewhere shows its figures and opens its own docs pages."""
    import shutil

    moved = shutil.copytree(quick_report, tmp_path / "elsewhere" / "copied report")
    page, errors, doc = _page_in_chromium(moved, tmp_path / "chromium")
    assert all(img["natural"] > 0 for img in page["images"]) and page["images"]
    assert all(ok for _, ok in page["toc"])
    assert doc["url"].startswith(moved.resolve().as_uri()) and doc["h1"], doc
    assert errors == []


def test_figures_named_in_the_docs_are_the_reports():
    """Every PNG README.md and docs/*.md name is a figure the code writes (none is committed)."""
    from pusupu.report import FIGURE_FILES

    root = Path(__file__).resolve().parents[1]
    texts = [root / "README.md", *sorted((root / "docs").glob("*.md"))]
    named = {m for f in texts for m in re.findall(r"[A-Za-z0-9_.<>-]+\.png", f.read_text())}
    sweep = {n for n in named if "_vs_" in n}  # a sweep's <metric>_vs_<x>[_<y>].png
    assert named - sweep <= set(FIGURE_FILES.values()), named - sweep - set(FIGURE_FILES.values())
    assert set(FIGURE_FILES.values()) - {"forces.png", "force_error.png", "sliders.png"} <= named
    committed = subprocess.run(["git", "ls-files", "*.png"], cwd=root, capture_output=True,
                               text=True).stdout.split()
    assert committed == []
