"""The analysis report (docs/report.md): every figure builds from a small store of real quick
searches, the page's table holds the store's numbers, the page needs no network, and a store
with nothing (or one model) says what is missing."""

from __future__ import annotations

import json
import re
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

import pinospine as ps
from pinospine import plots, stride_figures
from pinospine import report_figures as rf
from pinospine.errors import PinospineError
from pinospine.formulation import DEFAULT, formulation
from pinospine.report import RESULT_COLUMNS, slug
from pinospine.store import ResultStore, search_rows

# (model, speed, stride frequency, torque mapping): at rng 0 the first and third are feasible,
# the others complete but infeasible; the last is a second, non-physical formulation variant
POINTS = (("rigid", 7.5, 1.5, "physical"), ("rigid", 7.5, 1.8, "physical"), ("articulated", 7.5, 3.0, "physical"),
          ("articulated", 7.5, 2.7, "physical"), ("rigid", 7.5, 1.5, "dissertation"))
NON_PHYSICAL = formulation(None, torque_mapping="dissertation")


@pytest.fixture(scope="module")
def db(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("report") / "results.sqlite"
    with ResultStore(path) as store:
        for model, speed, sf, mapping in POINTS:
            r = ps.search_gait(model, speed, sf, budget="quick", rng=0, progress=False, refine=False,
                               torque_mapping=mapping)
            store.put_point(search_rows(r, budget="quick", rng=0))
    return path


@pytest.fixture(scope="module")
def rows(db) -> list[dict]:
    with ResultStore(db, readonly=True) as store:
        return store.points(with_gait=True, formulation=DEFAULT)


@pytest.fixture(scope="module")
def page(db, tmp_path_factory) -> Path:
    return ps.report(db, tmp_path_factory.mktemp("out") / "report", progress=False)


@pytest.fixture(scope="module")
def gaits(rows) -> list:
    """The complete stored gaits re-evaluated (the store keeps no trajectories)."""
    return [ps.reevaluate(json.loads(r["gait"])) for r in rf.drawable(rows)]


# ----------------------------------------------------------------------------- figures
def _check(fig) -> None:
    """Not blank (pixel variance of the rendered canvas, and data drawn) and every visible axes
    labelled (directly or through an axes it shares that axis with)."""
    import matplotlib.pyplot as plt

    fig.canvas.draw()
    pixels = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(float)
    assert pixels.std() > 5.0, "blank figure"
    visible = [ax for ax in fig.axes if ax.get_visible() and ax.axison]
    assert visible
    data = sum(len(ax.lines) + len(ax.patches) + len(ax.collections) for ax in visible)
    assert data > 0, "no data drawn"
    for ax in visible:
        for which, get in (("x", lambda a: a.get_xlabel()), ("y", lambda a: a.get_ylabel())):
            shared = ax.get_shared_x_axes() if which == "x" else ax.get_shared_y_axes()
            assert any(get(a) for a in shared.get_siblings(ax)), f"unlabelled {which} axis in {fig.axes}"
    plt.close(fig)


@pytest.mark.parametrize("model", ["rigid", "articulated"])
@pytest.mark.parametrize("name", ["plot_cot_and_work", "plot_vertical_impulse", "plot_impulsive_torque",
                                  "plot_joint_impulses", "plot_energy_fractions", "plot_best_cot"])
def test_store_figures_build(rows, model, name):
    fig = getattr(rf, name)(rows, model)
    _check(fig)
    assert model in fig._suptitle.get_text()


def test_figures_of_no_rows_say_so():
    fig = rf.plot_cot_and_work([], "rigid")
    assert any("no complete rigid gait" in t.get_text() for ax in fig.axes for t in ax.texts)


def test_comparison_figures_build(db, rows):
    _check(rf.plot_model_comparison(rows))
    with ResultStore(db, readonly=True) as store:
        variants = {f.label(): store.points(formulation=f) for f in store.formulations()}
    fig = rf.plot_variant_comparison(variants)
    _check(fig)
    labels = [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
    assert any("NON-PHYSICAL" in t for t in labels)


def test_nonphysical_rows_say_so_in_titles(db):
    with ResultStore(db, readonly=True) as store:
        rows = store.points(with_gait=True, formulation=NON_PHYSICAL)
    assert rows
    assert "NON-PHYSICAL" in rf.plot_cot_and_work(rows, "rigid")._suptitle.get_text()


def test_gait_figures_build(gaits):
    assert {g.model for g in gaits} == {"rigid", "articulated"}
    rigid = [g for g in gaits if g.model == "rigid"]
    _check(stride_figures.plot_energy_through_stride(rigid))
    fig = stride_figures.plot_stick_time_lapse(gaits)
    _check(fig)
    stance_marks = [ln for ax in fig.axes for ln in ax.lines if ln.get_marker() == "^"]
    assert stance_marks  # the stance foot is marked
    _check(stride_figures.plot_best_gait_energy({(g.model, g.speed): g for g in gaits}))


@pytest.mark.parametrize("model", ["rigid", "articulated"])
def test_transition_energy_figure(gaits, model):
    """The kinetic energy through the stride with each transition's jump, and the two largest
    jumps split per body: the parts drawn sum to the transition's kinetic-energy change."""
    got = [g for g in gaits if g.model == model]
    assert len(got) >= 2  # a few stride frequencies at one speed
    fig = stride_figures.plot_transition_energy(got)
    assert model in fig._suptitle.get_text()
    curve = fig.axes[0]
    legend = [t.get_text() for t in curve.get_legend().get_texts()]
    for lab in plots.TRANSITION_LABELS:
        assert f"jump at {plots.TRANSITION_NAMES[lab]}" in legend
    jumps = sorted(float(seg[1, 1] - seg[0, 1]) for c in curve.collections for seg in c.get_segments())
    for g in got:
        for t in g.transitions.values():  # each jump drawn from the energy before it to the energy after it
            assert min(abs(j - t.kinetic_energy_change) for j in jumps) < 1e-6 * max(1.0, abs(t.kinetic_energy_change))
    panels = {}
    for ax in fig.axes:
        if (ax.get_gid() or "").startswith("transition_bars:"):
            _, i, lab = ax.get_gid().split(":")
            panels.setdefault(int(i), {})[lab] = ax
    assert sorted(panels) == list(range(len(got)))
    for i, g in enumerate(got):
        largest = sorted(g.transitions, key=lambda lab: -abs(g.transitions[lab].kinetic_energy_change))[:2]
        assert list(panels[i]) == largest
        for lab, ax in panels[i].items():
            t = g.transitions[lab]
            parts = sum(tr + rot for tr, rot in t.energy_by_body.values())
            assert parts == pytest.approx(t.kinetic_energy_change, rel=1e-9, abs=1e-9)
            heights = [p.get_height() for p in ax.patches]
            assert len(heights) == 2 * len(t.energy_by_body)  # a translational and a rotational bar per body
            assert sum(heights) == pytest.approx(t.kinetic_energy_change, rel=1e-9, abs=1e-9)
            assert f"{t.kinetic_energy_change:+.1f} J" in ax.get_title()
    _check(fig)


def test_energy_figures_give_both_measures_of_work(gaits):
    g = next(g for g in gaits if g.model == "articulated")
    ke, act = g.metrics["kinetic_energy_work"], g.metrics["actuator_work"]
    assert ke > 0 and act > 0 and ke != pytest.approx(act)
    title = plots.plot_energy(g).axes[0].get_title()
    assert f"{ke:.1f} J by eq. 3.11" in title and f"{act:.1f} J by the actuators" in title
    assert f"×{act / ke:.1f}" in title
    ab = g.metrics["absolute_power_work"]
    assert f"{ab:.1f} J of absolute power" in title
    ank = g.metrics["absolute_power_ankle_work"]
    assert f"{ank:.1f} J of absolute power with the ankle actuated" in title
    assert title.endswith("the CoT uses the absolute power with the ankle actuated")  # the default

    def legend_texts(fig):
        return [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]

    for fig in (stride_figures.plot_energy_through_stride([g]),
                stride_figures.plot_best_gait_energy({(g.model, g.speed): g}),
                stride_figures.plot_transition_energy([g])):
        assert any(f"{ke:.0f} J eq. 3.11" in t and f"{act:.0f} J actuators" in t for t in legend_texts(fig))
    doc = g.to_dict(trajectories=False)
    del doc["metrics"]["actuator_work"]
    assert "actuators" not in plots.work_text(doc) and "eq. 3.11" in plots.work_text(doc)
    assert plots.work_text({"metrics": {}}) == ""


def test_comparison_numbers_follow_the_rows(rows):
    cmp = rf.comparison(rows)
    for (model, speed), r in cmp["best"].items():
        feasible = [x["cost_of_transport"] for x in rf.final_rows(rows, model) if x["feasible"]
                    and x["speed"] == speed]
        assert r["cost_of_transport"] == min(feasible)
    for s, ratio in cmp["ratio"].items():
        assert ratio == pytest.approx(cmp["best"]["articulated", s]["cost_of_transport"]
                                      / cmp["best"]["rigid", s]["cost_of_transport"])


def test_impulse_limited_fit_reads_the_crossing():
    rows = [{"model": "rigid", "speed": 7.0, "stride_frequency": sf, "stage": "optimisation", "feasible": 1,
             "complete": 1, "cost_of_transport": 0.1 + 0.1 * sf, "max_vertical_impulse": 80.0 - 20.0 * sf}
            for sf in (0.9, 1.2, 1.5, 1.8)]
    sf, cot = rf.impulse_limited(rows, "rigid")[7.0]
    assert sf == pytest.approx(1.5) and cot == pytest.approx(0.25)


def test_ground_force_figure_draws_the_impulses(gaits):
    g = next(g for g in gaits if g.model == "rigid")
    doc = g.to_dict()
    fig = plots.plot_ground_forces(g)
    title = fig.axes[0].get_title()
    for part in (g.model, f"{g.speed:g} m/s", f"{g.stride_frequency:g} strides/s", f"CoT {g.cost_of_transport:.3f}",
                 "vertical momentum"):
        assert part in title
    twin = fig.axes[1]
    assert "N·s" in twin.get_ylabel() and len(twin.lines) >= 4 * 2  # Iz and Ix markers of the four foot transitions
    # the stride's vertical momentum balances its weight: sum Iz + stance integral of Fz = M g T
    vm = plots.vertical_momentum(doc)
    assert vm["impulses"] + vm["stance"] == pytest.approx(vm["weight"], rel=2e-3)
    assert vm["impulses"] > vm["stance"]
    for fn in (plots.plot_energy, plots.plot_work_shares, plots.plot_stick_figures):
        fig = fn(g)
        assert f"CoT {g.cost_of_transport:.3f}" in fig.axes[0].get_title()
        assert any("1a1b mid-flight" in t.get_text() for t in fig.texts)  # the phase codes explained


# ----------------------------------------------------------------------------- the page
class _Tables(HTMLParser):
    """Every table of a page: ``{id: [[(text, attrs), ...] per row]}``; and every src/href."""

    def __init__(self):
        super().__init__()
        self.tables, self.links, self._table, self._row, self._cell = {}, [], None, None, None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for k in ("src", "href"):
            if k in a:
                self.links.append(a[k])
        if tag == "table":
            self._table = self.tables.setdefault(a.get("id") or f"table{len(self.tables)}", [])
        elif tag == "tr" and self._table is not None:
            self._row = []
            self._table.append(self._row)
        elif tag in ("td", "th") and self._row is not None:
            self._cell = [a, ""]

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[1] += data

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._row.append((self._cell[1].strip(), self._cell[0]))
            self._cell = None
        elif tag == "table":
            self._table = None


def _parse(path: Path) -> _Tables:
    p = _Tables()
    p.feed(path.read_text(encoding="utf-8"))
    return p


def test_page_table_equals_the_store(page, rows):
    tables = _parse(page).tables
    body = tables[f"results-{slug(DEFAULT)}"]
    assert [c for c, _ in body[0]] == list(RESULT_COLUMNS)
    stored = rf.final_rows(rows)
    assert len(body) - 1 == len(stored)
    spec = {"cost of transport": ("cost_of_transport", ".4f"), "total work J": ("total_work", ".1f"),
            "largest vertical impulse N·s": ("max_vertical_impulse", ".2f"),
            "largest impulsive torque N·m·s": ("max_impulsive_torque", ".2f"), "speed m/s": ("speed", "g"),
            "stride frequency 1/s": ("stride_frequency", "g")}
    for r, cells in zip(stored, body[1:], strict=True):
        by = dict(zip(RESULT_COLUMNS, cells, strict=True))
        assert by["model"][0] == r["model"]
        assert by["feasible"][0].startswith("yes" if r["feasible"] else "no")
        for col, (key, fmt) in spec.items():
            value = abs(r[key]) if key == "max_vertical_impulse" else r[key]
            text, attrs = by[col]
            assert float(attrs["data-value"]) == value  # exactly the stored number
            assert text == format(value, fmt)


def test_page_best_cot_is_the_stores_least(page, rows):
    tables = _parse(page).tables
    summary = next(t for k, t in tables.items() if t and t[0][0][0] == "speed m/s")
    row = next(r for r in summary[1:] if r[0][0] == "7.5")
    for model, cell in (("rigid", row[1]), ("articulated", row[2])):
        feasible = [r["cost_of_transport"] for r in rf.final_rows(rows, model) if r["feasible"] and r["speed"] == 7.5]
        if feasible:
            assert float(cell[1]["data-value"]) == min(feasible)
        else:
            assert cell[0] == "–"


def test_page_is_self_contained(page):
    text = page.read_text(encoding="utf-8")
    links = _parse(page).links
    assert links
    for link in links:
        assert not re.match(r"^(https?:)?//", link), link
        if link.startswith(("#", "data:")):
            continue
        assert (page.parent / link).is_file(), link  # a local file the report wrote
    assert not re.search(r"url\(\s*['\"]?(https?:)?//", text)
    assert text.count("data:image/png;base64,") >= 2 * 8 + 3  # the figures are embedded
    for html_file in (page.parent / "playback").rglob("*.html"):
        for src in re.findall(r'<script src="([^"]+)"', html_file.read_text()):
            assert (html_file.parent / src).is_file()


def test_page_labels_the_nonphysical_variant_and_links_playback(page, rows):
    text = page.read_text(encoding="utf-8")
    assert f'id="v-{slug(NON_PHYSICAL)}"' in text and "NON-PHYSICAL" in text
    best = rf.best(rows)
    assert best  # the fixture's points include feasible ones
    pages = sorted(p.name for p in (page.parent / "playback" / "default").glob("*.html"))
    assert pages == sorted(f"{m}_{s:g}ms.html" for m, s in best)  # one per best gait
    for m, s in best:
        assert f'href="playback/default/{m}_{s:g}ms.html"' in text
    assert (page.parent / "figures" / "default" / "comparison.png").stat().st_size > 10_000
    for m in ("rigid", "articulated"):  # the transition-energy figure, per model
        assert (page.parent / "figures" / "default" / f"{m}_transition_energy_7.5ms.png").stat().st_size > 10_000


def test_page_loads_headless_without_network(page):
    chromium = Path("/usr/bin/chromium")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        sync_playwright = None
    if not chromium.exists() or sync_playwright is None:
        pytest.skip("needs /usr/bin/chromium and the playwright package "
                    f"({'no chromium' if not chromium.exists() else ''}"
                    f"{', ' if not chromium.exists() and sync_playwright is None else ''}"
                    f"{'no playwright' if sync_playwright is None else ''})")
    errors, requests = [], []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(chromium), headless=True)
        ctx = browser.new_context(offline=True)
        pg = ctx.new_page()
        pg.on("pageerror", lambda e: errors.append(str(e)))

        def route(r):
            requests.append(r.request.url)
            return r.continue_() if r.request.url.startswith(("file:", "data:")) else r.abort()

        pg.route("**/*", route)
        pg.goto(page.resolve().as_uri())
        pg.wait_for_load_state("load")
        browser.close()
    assert not errors
    assert all(u.startswith(("file:", "data:")) for u in requests)


def test_empty_store_gives_a_page_that_says_so(tmp_path):
    db = tmp_path / "empty.sqlite"
    ResultStore(db).close()
    text = ps.report(db, tmp_path / "out", progress=False).read_text(encoding="utf-8")
    assert "holds no points" in text and "<img" not in text
    with pytest.raises(PinospineError, match="no results database"):
        ps.report(tmp_path / "missing.sqlite", tmp_path / "out2", progress=False)
    (tmp_path / "file").write_text("")
    with pytest.raises(PinospineError, match="is a file"):
        ps.report(db, tmp_path / "file", progress=False)


def test_formulation_not_stored_says_so(db, tmp_path):
    text = ps.report(db, tmp_path, formulation={"timing": "mean_speed"}, progress=False,
                     playback=False).read_text(encoding="utf-8")
    assert "holds no points of the formulation" in text and "mean-speed timing" in text


def _one_model_report(db, model: str, tmp_path) -> tuple[Path, str]:
    """The report of a store holding only ``model``'s default points of ``db``: (page, its text)."""
    one = tmp_path / f"{model}.sqlite"
    with ResultStore(db, readonly=True) as src, ResultStore(one) as dst:
        for r in src.points(model=model, with_gait=True, formulation=DEFAULT):
            dst.put_point([r])
    path = ps.report(one, tmp_path / "out", progress=False, playback=False)
    return path, path.read_text(encoding="utf-8")


def test_one_model_store_says_what_is_missing(db, tmp_path):
    path, text = _one_model_report(db, "rigid", tmp_path)
    assert "holds no articulated points" in text
    assert (path.parent / "figures" / "default" / "rigid_cot_work.png").is_file()
    assert not (path.parent / "figures" / "default" / "comparison.png").exists()
    assert "Could not draw" not in text


def test_cli_report(tmp_path, capsys):
    from pinospine.cli import main

    db = tmp_path / "empty.sqlite"
    ResultStore(db).close()
    assert main(["report", "--db", str(db), "-o", str(tmp_path / "rep"), "--quiet"]) == 0
    assert "holds no points" in (tmp_path / "rep" / "index.html").read_text()
    assert str(tmp_path / "rep" / "index.html") in capsys.readouterr().out
    (tmp_path / "f").write_text("")
    assert main(["report", "--db", str(db), "-o", str(tmp_path / "f")]) == 2
    assert "is a file" in capsys.readouterr().err
    assert main(["report", "--db", str(tmp_path / "none.sqlite"), "-o", str(tmp_path / "rep2")]) == 2
    assert not (tmp_path / "rep2").exists()  # nothing written for a store that is not there


def test_viewer_script_shared(tmp_path, gaits):
    from pinospine.playback import gait_page, write_viewer_script

    script = write_viewer_script(tmp_path)
    text = gait_page(gaits[0], tmp_path / "p.html", fps=10, strides=1, viewer_script="meshcat.min.js")
    assert '<script src="meshcat.min.js"></script>' in text and script.is_file()
    assert len(text) < script.stat().st_size  # the viewer is not inlined


# ----------------------------------------------------------------------------- derived robots' pairs
# a derived pair whose two backs both have a feasible gait at the Froude-scaled 7.5 m/s in the
# committed robots results (docs/robots/quick.jsonl.gz, tools/robots_table.py --compute: quick
# searches with the refinement, each robot's own bounds), imported rather than searched again
DERIVED = (("laikago", 6.847, 2.3), ("laikago_spine", 6.847, 3.286))
ROBOTS_EXPORT = Path(__file__).resolve().parents[1] / "docs" / "robots" / "quick.jsonl.gz"


@pytest.fixture(scope="module")
def derived_db(db, tmp_path_factory) -> Path:
    """The fixture store's default points and a derived pair, laikago and laikago_spine.

    The pair's stored gaits (docs/robots/quick.jsonl.gz) were computed under the absolute power
    with the ankle netted, the default formulation when that table was made; they are stored
    here under today's default key, because these tests are about how the report pairs a
    derived robot with its spine variant and lays out their comparison, not about the numbers
    (which the report reads from the rows as stored)."""
    import gzip

    folder = tmp_path_factory.mktemp("derived")
    path, pair = folder / "results.sqlite", folder / "pair.jsonl.gz"
    with gzip.open(ROBOTS_EXPORT, "rt") as f, gzip.open(pair, "wt") as out:
        for line in f:
            if json.loads(line)["model"] in ("laikago", "laikago_spine"):
                out.write(line)
    staged = folder / "staged.sqlite"
    with ResultStore(staged) as st:
        assert st.import_rows(pair) > 0
        forms = st.formulations()
        assert len(forms) == 1
        imported = st.points(with_gait=True, formulation=forms[0])
    with ResultStore(db, readonly=True) as src, ResultStore(path) as dst:
        for r in src.points(with_gait=True, formulation=DEFAULT):
            dst.put_point([r])
        points: dict[tuple, list[dict]] = {}
        for r in imported:  # each point's rows together, as a search stores them
            points.setdefault((r["model"], r["speed"], r["stride_frequency"]), []).append(
                {**r, "formulation": DEFAULT.key()})
        for rows_ in points.values():
            assert dst.put_point(rows_) == len(rows_)
    return path


@pytest.fixture(scope="module")
def derived_rows(derived_db) -> list[dict]:
    with ResultStore(derived_db, readonly=True) as store:
        return store.points(with_gait=True, formulation=DEFAULT)


def test_backs_pair_by_name():
    from pinospine import robots

    assert rf.back_pair("rigid") == rf.back_pair("articulated") == ("rigid", "articulated")
    for name in robots.model_names():
        robot, spine = robots.parse_name(name)
        assert rf.back_pair(name) == (robot, robots.model_name(robot, True))
        assert rf.has_spine(name) == spine
    assert rf.models_of([{"model": m, "speed": 1.0, "stride_frequency": 1.0}
                         for m in ("go1_spine", "a1", "articulated", "go1", "rigid")]) == \
        ["rigid", "articulated", "a1", "go1", "go1_spine"]


def test_derived_pair_is_compared(derived_rows):
    pair = ("laikago", "laikago_spine")
    assert rf.back_pairs(derived_rows) == [rf.MODELS, pair]
    cmp = rf.comparison(derived_rows, pair)
    assert {m for m, _ in cmp["best"]} == set(pair)  # both feasible: DERIVED
    speed = DERIVED[0][1]
    assert cmp["ratio"][speed] == pytest.approx(cmp["best"]["laikago_spine", speed]["cost_of_transport"]
                                                / cmp["best"]["laikago", speed]["cost_of_transport"])
    assert {m for m, _ in rf.comparison(derived_rows)["best"]} <= set(rf.MODELS)  # the built-in pair apart
    fig = rf.plot_model_comparison(derived_rows, pair=pair)
    labels = [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
    assert any(t.startswith("laikago, ") for t in labels) and any(t.startswith("laikago_spine, ") for t in labels)
    assert "laikago_spine / laikago" in fig.axes[1].get_ylabel()
    assert "laikago against laikago_spine" in fig._suptitle.get_text()
    _check(fig)
    _check(rf.plot_variant_comparison({"default": derived_rows}, pair=pair))


def test_report_compares_each_pair(derived_db, derived_rows, tmp_path):
    path = ps.report(derived_db, tmp_path / "out", progress=False, playback=False)
    text = path.read_text(encoding="utf-8")
    assert "Could not draw" not in text and "holds no" not in text
    figures = path.parent / "figures" / "default"
    for name in ("comparison", "best_gaits_sticks", "best_gaits_energy"):  # one comparison per pair
        assert (figures / f"{name}.png").is_file() and (figures / f"{name}_laikago.png").is_file()
    speed = DERIVED[0][1]
    for m in ("laikago", "laikago_spine"):
        for name in ("cot_work", "vertical_impulse", "energy_fractions", f"energy_{speed:g}ms",
                     f"transition_energy_{speed:g}ms"):
            assert (figures / f"{m}_{name}.png").is_file(), (m, name)
    tables = _parse(path).tables
    builtin, derived = tables["summary-default"], tables["summary-default_laikago"]
    assert [c for c, _ in builtin[0]][1:4] == ["rigid least CoT (SF 1/s)", "articulated least CoT (SF 1/s)",
                                               "articulated / rigid"]
    assert [c for c, _ in derived[0]][1:4] == ["laikago least CoT (SF 1/s)", "laikago_spine least CoT (SF 1/s)",
                                               "laikago_spine / laikago"]
    cmp = rf.comparison(derived_rows, ("laikago", "laikago_spine"))
    (row,) = derived[1:]
    assert float(row[0][1]["data-value"]) == speed
    assert float(row[1][1]["data-value"]) == cmp["best"]["laikago", speed]["cost_of_transport"]
    assert float(row[2][1]["data-value"]) == cmp["best"]["laikago_spine", speed]["cost_of_transport"]
    assert float(row[3][1]["data-value"]) == cmp["ratio"][speed]


def test_report_of_one_derived_model_says_what_is_missing(derived_db, tmp_path):
    path, text = _one_model_report(derived_db, "laikago_spine", tmp_path)
    assert "holds no laikago points" in text and "holds no rigid points" not in text
    assert not (path.parent / "figures" / "default" / "comparison_laikago.png").exists()
    assert (path.parent / "figures" / "default" / "laikago_spine_cot_work.png").is_file()
    assert "Could not draw" not in text
