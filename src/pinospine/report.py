"""The analysis report of a results store: PNG figures and one self-contained HTML page
(docs/report.md).

:func:`report` reads whatever points the store holds — two quick points or the full grid,
one formulation variant or several — and writes into its output folder:

- ``index.html``: the page, with every figure embedded (no network request), a results table
  per formulation variant, the comparison of the backs and links to the playback pages;
- ``figures/<variant>/*.png``: every figure as a PNG file;
- ``playback/<variant>/<model>_<speed>.html``: the browser playback of each best gait
  (:func:`pinospine.playback.gait_page`), sharing one viewer script, ``playback/meshcat.min.js``.

Each figure is a public function of :mod:`pinospine.report_figures` (store rows) or
:mod:`pinospine.plots` (gaits with trajectories); the stored documents carry no trajectories,
so the few gaits drawn through the stride are re-evaluated from their decision vectors
(:func:`pinospine.gait.reevaluate`). The backs are compared in pairs — each rigid-back model
with its spine counterpart, ``rigid`` with ``articulated`` and a derived robot ``X`` with
``X_spine`` (:func:`pinospine.report_figures.back_pair`) — one comparison per pair stored. An
empty store, a formulation the store does not hold or a store with one model of a pair only
gives a page that says what is missing.
"""

from __future__ import annotations

import base64
import datetime
import html
import io
import math
import os
import re
import sys
import warnings
from collections.abc import Callable
from pathlib import Path

from . import plots, stride_figures
from . import report_figures as rf
from .constraints import IMPULSE_LIMIT
from .cycle import PHASE_LABELS
from .errors import PinospineError
from .formulation import DEFAULT, Formulation
from .formulation import formulation as make_formulation
from .store import ResultStore

COMPARISON_SPEEDS = (6.0, 7.5, 9.0)  # m/s: the best gaits shown side by side (those stored)
PROFILE_SPEED = 7.5  # m/s: the speed whose gaits are drawn through the stride (else the best-covered one)
PROFILE_GAITS = 4  # stride frequencies drawn through the stride per model


def check_output_dir(out: str | Path, create: bool = True, name: str = "out") -> Path:
    """The output folder, checked before any work: refuses (``PinospineError`` naming the
    argument ``name``) a path that is a file, or a folder that cannot be written or created;
    creates it when ``create``."""
    p = Path(out)
    if str(out) == "":
        raise PinospineError(f"{name}: expected a folder for the report, got an empty path")
    if p.exists() and not p.is_dir():
        raise PinospineError(f"{name}: {str(p)!r} is a file; expected a folder for the report")
    parent = p
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if parent.exists() and not parent.is_dir():
        raise PinospineError(f"{name}: cannot create the folder {str(p)!r}: {str(parent)!r} is a file, not a folder")
    if not os.access(parent, os.W_OK):
        raise PinospineError(f"{name}: cannot create or write the folder {str(p)!r}: {str(parent)!r} is not writable")
    if create:
        try:
            p.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise PinospineError(f"{name}: cannot create the folder {str(p)!r}: {exc.strerror or exc}") from exc
    return p


def slug(form: Formulation) -> str:
    """A file-name-safe name of a formulation (``default`` for the default one)."""
    return "default" if form == DEFAULT else re.sub(r"[^a-z0-9]+", "-", form.label().lower()).strip("-")


def variant_name(form: Formulation) -> str:
    return form.label() + (" (default)" if form == DEFAULT else "")


# ----------------------------------------------------------------------------- page building
class _Page:
    """The page's parts in order; a part is text or a job run later under the progress bar."""

    def __init__(self, out: Path, dpi: int):
        self.out, self.dpi = out, dpi
        self.parts: list = []
        self.jobs: list[tuple[int, str, Callable[[], str]]] = []
        self.problems: list[str] = []

    def add(self, text: str) -> None:
        self.parts.append(text)

    def later(self, what: str, job: Callable[[], str]) -> None:
        self.jobs.append((len(self.parts), what, job))
        self.parts.append("")

    def figure(self, rel: str, make: Callable, caption: str) -> None:
        """A figure drawn by ``make()`` (a Figure, or None when there is nothing to draw),
        written to ``figures/rel`` and embedded."""

        def job() -> str:
            import matplotlib.pyplot as plt

            fig = make()
            if fig is None:
                return f'<p class="note">{html.escape(caption)}: nothing to draw.</p>'
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=self.dpi)
            plt.close(fig)
            path = self.out / "figures" / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(buf.getvalue())
            data = base64.b64encode(buf.getvalue()).decode("ascii")
            return (f'<figure><img alt="{html.escape(caption)}" src="data:image/png;base64,{data}">'
                    f'<figcaption>{html.escape(caption)} (<a href="figures/{html.escape(rel)}">PNG</a>)'
                    "</figcaption></figure>")

        self.later(rel, job)

    def run(self, progress: bool) -> None:
        from tqdm import tqdm

        for index, what, job in tqdm(self.jobs, desc="pinospine report", unit="step", disable=not progress,
                                     file=sys.stderr):
            try:
                self.parts[index] = job()
            except Exception as exc:  # noqa: BLE001 - one figure that cannot be drawn must not lose the page
                msg = f"{what}: {type(exc).__name__}: {exc}"
                self.problems.append(msg)
                warnings.warn(f"pinospine report: {msg}", stacklevel=2)
                self.parts[index] = f'<p class="problem">Could not draw {html.escape(msg)}</p>'

    def text(self) -> str:
        return "\n".join(self.parts)


class _Gaits:
    """Stored gaits re-evaluated (with trajectories) once each; None when that fails."""

    def __init__(self):
        self.cache: dict[int, object] = {}

    def __call__(self, row: dict):
        key = id(row)
        if key not in self.cache:
            from .gait import reevaluate

            try:
                g = reevaluate(rf.document(row))
                self.cache[key] = g if g.complete else None
            except (PinospineError, ValueError, ArithmeticError):
                self.cache[key] = None
        return self.cache[key]

    def many(self, rows) -> list:
        return [g for g in (self(r) for r in rows) if g is not None]


# ----------------------------------------------------------------------------- tables
def _num(v, spec: str) -> str:
    """A numeric table cell carrying the stored value exactly in ``data-value``."""
    if v is None or not math.isfinite(float(v)):
        return '<td class="num">–</td>'
    return f'<td class="num" data-value="{float(v)!r}">{format(float(v), spec)}</td>'


RESULT_COLUMNS = ("model", "speed m/s", "stride frequency 1/s", "feasible", "cost of transport",
                  "total work J", "largest vertical impulse N·s", "largest impulsive torque N·m·s",
                  "at (joint@transition)", "violations", "budget")


def results_table(rows, table_id: str = "results") -> str:
    """Every stored point (final stage) of one formulation as an HTML table; numeric cells
    carry the stored value in ``data-value``."""
    out = [f'<table class="results" id="{html.escape(table_id)}"><thead><tr>'
           + "".join(f"<th>{html.escape(c)}</th>" for c in RESULT_COLUMNS) + "</tr></thead><tbody>"]
    for r in rf.final_rows(rows):
        feasible = "yes" if r["feasible"] else ("no" if r.get("complete") else "no (incomplete)")
        out.append(f'<tr data-model="{html.escape(r["model"])}"><td>{html.escape(r["model"])}</td>'
                   + _num(r["speed"], "g") + _num(r["stride_frequency"], "g") + f"<td>{feasible}</td>"
                   + _num(r.get("cost_of_transport"), ".4f") + _num(r.get("total_work"), ".1f")
                   + _num(abs(r["max_vertical_impulse"]) if r.get("max_vertical_impulse") is not None else None, ".2f")
                   + _num(r.get("max_impulsive_torque"), ".2f")
                   + f"<td>{html.escape(str(r.get('max_impulsive_torque_joint') or '–'))}@"
                     f"{html.escape(str(r.get('max_impulsive_torque_where') or '–'))}</td>"
                   + f"<td class=\"num\">{r.get('n_violations') if r.get('n_violations') is not None else '–'}</td>"
                   + f"<td>{html.escape(str(r.get('budget') or '–'))}</td></tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def _summary_table(rows, links: dict, pair: tuple[str, str] = rf.MODELS, table_id: str = "") -> str:
    """Per speed: each back of ``pair``'s least CoT (its stride frequency; linked to its
    playback page), the spine / rigid-back ratio, the impulse-limited CoT and ratio."""
    cmp = rf.comparison(rows, pair)
    rigid, spine = cmp["pair"]
    speeds = sorted({s for _, s in cmp["best"]} | {s for m in cmp["pair"] for s in cmp["limited"][m]})
    head = ["speed m/s", f"{rigid} least CoT (SF 1/s)", f"{spine} least CoT (SF 1/s)", f"{spine} / {rigid}",
            f"{rigid} CoT at {IMPULSE_LIMIT:g} N·s (fit)", f"{spine} CoT at {IMPULSE_LIMIT:g} N·s (fit)",
            f"{spine} / {rigid} (fit)"]
    ident = f' id="{html.escape(table_id)}"' if table_id else ""
    out = [f'<table class="summary"{ident} data-pair="{html.escape(rigid)} {html.escape(spine)}"><thead><tr>'
           + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr></thead><tbody>"]
    for s in speeds:
        cells = [_num(s, "g")]
        for m in cmp["pair"]:
            b = cmp["best"].get((m, s))
            if b is None:
                cells.append("<td>–</td>")
                continue
            text = f"{b['cost_of_transport']:.4f} ({float(b['stride_frequency']):g})"
            link = links.get((m, s))
            if link:
                text = f'<a href="{html.escape(link)}" title="browser playback">{text}</a>'
            cells.append(f'<td class="num" data-value="{float(b["cost_of_transport"])!r}">{text}</td>')
        cells.append(_num(cmp["ratio"].get(s), ".2f"))
        for m in cmp["pair"]:
            lim = cmp["limited"][m].get(s)
            cells.append(_num(lim[1] if lim else None, ".4f"))
        cells.append(_num(cmp["ratio_limited"].get(s), ".2f"))
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</tbody></table>")
    cross = ", ".join(f"{x:.2f} m/s" for x in cmp["crossings"])
    cross_l = ", ".join(f"{x:.2f} m/s" for x in cmp["crossings_limited"])
    if cmp["ratio"]:
        out.append(f"<p>Crossover speed ({html.escape(spine)} / {html.escape(rigid)} least CoT through 1): "
                   f"{cross or 'none among the speeds computed'}; with the impulse-limited CoT: "
                   f"{cross_l or 'none among the speeds computed'}.</p>")
    return "\n".join(out)


# ----------------------------------------------------------------------------- choices
def _profile_rows(rows) -> tuple[float | None, list[dict]]:
    """The speed drawn through the stride (7.5 m/s if stored, else the best-covered) and up to
    PROFILE_GAITS complete points of it spread over stride frequency (the least-CoT one kept)."""
    groups = rf.by_speed(rf.drawable(rows))
    if not groups:
        return None, []
    speed = PROFILE_SPEED if PROFILE_SPEED in groups else max(groups, key=lambda s: (len(groups[s]), -s))
    rs = groups[speed]
    if len(rs) <= PROFILE_GAITS:
        return speed, rs
    pick = {round(i * (len(rs) - 1) / (PROFILE_GAITS - 1)) for i in range(PROFILE_GAITS)}
    lo = rf.least_cot(rs)
    if lo is not None and rs.index(lo) not in pick:
        pick.discard(min(pick, key=lambda i: abs(i - rs.index(lo))))
        pick.add(rs.index(lo))
    return speed, [rs[i] for i in sorted(pick)]


def _comparison_speeds(best: dict) -> list[float]:
    speeds = sorted({s for _, s in best})
    chosen = [s for s in COMPARISON_SPEEDS if s in speeds]
    if chosen or not speeds:
        return chosen
    return sorted({speeds[0], speeds[len(speeds) // 2], speeds[-1]})


# ----------------------------------------------------------------------------- sections
def _variant_section(page: _Page, gaits: _Gaits, form: Formulation, rows: list[dict], playback: bool) -> None:
    name, key = variant_name(form), slug(form)
    badge = "" if form.physical else ' <span class="nonphys">NON-PHYSICAL</span>'
    page.add(f'<section id="v-{key}"><h2>Formulation: {html.escape(name)}{badge}</h2>')
    page.add(f"<p><code>{html.escape(form.key())}</code></p>")
    if not form.physical:
        page.add('<p class="nonphys">NON-PHYSICAL: the dissertation\'s torque mapping (Appendix B, DgsT) puts the '
                 "hip torques on the torso angle too, a moment the ground never supplies.</p>")
    models = rf.models_of(rows)
    pairs = rf.back_pairs(rows)
    counts = "; ".join(f"{m}: {len(rf.final_rows(rows, m))} points stored, "
                       f"{sum(1 for r in rf.final_rows(rows, m) if r['feasible'])} feasible" for m in models)
    page.add(f"<p>{html.escape(counts)}.</p>")
    for pair in pairs:
        for m in pair:
            if m not in models:
                page.add(f'<p class="missing">The store holds no {html.escape(m)} points under this formulation: '
                         f"the comparison of the backs ({html.escape(pair[0])} against {html.escape(pair[1])}) "
                         f"needs both models (fill it with <code>pinospine sweep --model {html.escape(m)} --db "
                         "…</code>).</p>")
    best = rf.best(rows)
    links: dict[tuple[str, float], str] = {}
    if playback:
        for (m, s), r in sorted(best.items()):
            rel = f"playback/{key}/{m}_{s:g}ms.html"
            links[m, s] = rel
            page.later(rel, _playback_job(page.out, gaits, r, rel))
    title = f" — {name}"
    for pair in pairs:
        _pair_section(page, gaits, key, pair, rows, models, best, links, title)
    if links:
        items = "".join(f'<li><a href="{html.escape(rel)}">{html.escape(m)} {s:g} m/s</a> '
                        f"(SF {float(best[m, s]['stride_frequency']):g} 1/s, CoT "
                        f"{best[m, s]['cost_of_transport']:.4f})</li>" for (m, s), rel in sorted(links.items()))
        page.add(f'<details><summary>Browser playback of each best gait</summary><ul>{items}</ul></details>')
    for m in models:
        _model_section(page, gaits, key, m, rows, title)
    page.add(f"<h3>All stored points ({len(rf.final_rows(rows))})</h3>")
    page.add(f"<details><summary>results table</summary>{results_table(rows, f'results-{key}')}</details></section>")


def _pair_section(page: _Page, gaits: _Gaits, key: str, pair: tuple[str, str], rows, models, best: dict,
                  links: dict, title: str) -> None:
    """The comparison of one pair of backs (rigid back, spine): its figure and summary table
    when both are stored (else the best gaits of the one that is), and its best gaits drawn
    through the stride."""
    rigid, spine = pair
    suffix = rf.pair_suffix(pair)
    best = {k: r for k, r in best.items() if k[0] in pair}
    table_id = f"summary-{key}{suffix}"
    if rigid in models and spine in models:
        page.add("<h3>Rigid against articulated</h3>" if pair == rf.MODELS else
                 f"<h3>{html.escape(rigid)} (rigid back) against {html.escape(spine)} (spine)</h3>")
        page.figure(f"{key}/comparison{suffix}.png", lambda: rf.plot_model_comparison(
            rows, title=f"{rigid} against {spine}: best cost of transport" + title, pair=pair),
            f"Least cost of transport against speed for {rigid} and {spine} (solid) and the CoT read where the fitted "
            f"largest vertical impulse reaches {IMPULSE_LIMIT:g} N·s (dashed); right: {spine} / {rigid} ratio and "
            "the crossover speeds")
        page.add(_summary_table(rows, links, pair, table_id))
    elif best:
        page.add(f"<h3>Best gaits of {html.escape(rigid if rigid in models else spine)}</h3>"
                 + _summary_table(rows, links, pair, table_id))
    speeds = _comparison_speeds(best)
    chosen = {(m, s): r for (m, s), r in best.items() if s in speeds}
    if chosen:
        order = sorted(chosen, key=lambda k: (k[1], rf.has_spine(k[0])))
        page.figure(f"{key}/best_gaits_sticks{suffix}.png", lambda: _best_sticks(gaits, chosen, order, title),
                    f"Best gait of {' and '.join(m for m in pair if m in models)} at "
                    f"{', '.join(f'{s:g}' for s in speeds)} m/s: stick-figure time lapse of the stride (stance foot "
                    "marked)")
        page.figure(f"{key}/best_gaits_energy{suffix}.png", lambda: _best_energy(gaits, chosen, title),
                    "Kinetic and potential energy through the stride of the same best gaits (legend: the measures "
                    "of each gait's work, eq. 3.11's, the actuators' and the absolute power)")


def _model_section(page: _Page, gaits: _Gaits, key: str, m: str, rows, title: str) -> None:
    page.add(f"<h3>{html.escape(m)}</h3>")
    figs = (("cot_work", rf.plot_cot_and_work, "cost of transport and total work against stride frequency",
             "Cost of transport and total work per stride (eq. 3.11) against stride frequency, one curve per speed"),
            ("vertical_impulse", rf.plot_vertical_impulse, "largest vertical impulse against stride frequency",
             f"Largest vertical foot impulse against stride frequency, the {IMPULSE_LIMIT:g} N·s line, each speed's "
             "least-CoT stride frequency marked"),
            ("impulsive_torque", rf.plot_impulsive_torque, "largest impulsive torque against stride frequency",
             "Largest impulsive torque (any joint or ankle, any transition) against stride frequency"),
            ("joint_impulses", rf.plot_joint_impulses, "impulsive torques by joint",
             "Impulsive torques of the haunch, shoulder and spine at each transition (marker), colour per speed"),
            ("energy_fractions", rf.plot_energy_fractions, "fractional energy of each transition and stance",
             "Fraction of the stride's work done at each transition and stance, every speed and stride frequency; "
             "least-CoT point of each speed starred"),
            ("best_cot", rf.plot_best_cot, "best cost of transport against speed",
             f"Least cost of transport against speed and the CoT where the fitted impulse reaches {IMPULSE_LIMIT:g} "
             "N·s"))
    for name, fn, what, caption in figs:
        page.figure(f"{key}/{m}_{name}.png", lambda fn=fn, what=what: fn(rows, m, title=f"{m}: {what}{title}"),
                    caption)
    speed, picked = _profile_rows(rf.final_rows(rows, m))
    if speed is None:
        return
    page.figure(f"{key}/{m}_energy_{speed:g}ms.png",
                lambda: _gait_figure(gaits, picked, stride_figures.plot_energy_through_stride,
                                     f"{m}, {speed:g} m/s: energy through the stride{title}"),
                f"Potential and kinetic energy through the stride at {speed:g} m/s for a few stride frequencies "
                "(legend: the measures of each gait's work, eq. 3.11's, the actuators' and the absolute power)")
    page.figure(f"{key}/{m}_transition_energy_{speed:g}ms.png",
                lambda: _gait_figure(gaits, picked, stride_figures.plot_transition_energy,
                                     f"{m}, {speed:g} m/s: kinetic-energy change at each transition{title}"),
                f"Kinetic energy through the stride at {speed:g} m/s for the same stride frequencies, each "
                "transition's jump drawn in its colour; right: each gait's two largest jumps split per body into "
                "translational and rotational parts")
    page.figure(f"{key}/{m}_time_lapse_{speed:g}ms.png",
                lambda: _gait_figure(gaits, picked, stride_figures.plot_stick_time_lapse,
                                     f"{m}, {speed:g} m/s: stride time lapse{title}"),
                f"Stick-figure time lapse of the stride at {speed:g} m/s for the same stride frequencies (stance foot "
                "marked)")


def _gait_figure(gaits: _Gaits, rows, fn, title: str):
    got = gaits.many(rows)
    return fn(got, title=title) if got else None


def _best_sticks(gaits: _Gaits, chosen: dict, order, title: str):
    pairs = [(k, gaits(chosen[k])) for k in order]
    pairs = [(k, g) for k, g in pairs if g is not None]
    if not pairs:
        return None
    labels = [plots.gait_title(g.to_dict(trajectories=False)) for _, g in pairs]
    return stride_figures.plot_stick_time_lapse([g for _, g in pairs], labels=labels,
                                       title=f"best gait of each back, stride time lapse{title}")


def _best_energy(gaits: _Gaits, chosen: dict, title: str):
    got = {k: gaits(r) for k, r in chosen.items()}
    got = {k: g for k, g in got.items() if g is not None}
    if not got:
        return None
    return stride_figures.plot_best_gait_energy(got, title=f"energy through the stride of each back's best gait{title}")


def _playback_job(out: Path, gaits: _Gaits, row: dict, rel: str) -> Callable[[], str]:
    def job() -> str:
        from .playback import gait_page, write_viewer_script

        g = gaits(row)
        if g is None:
            raise PinospineError(f"{rel}: the stored gait could not be re-evaluated")
        path = out / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        script = write_viewer_script(out / "playback")
        gait_page(g, path, fps=30, strides=2, viewer_script=os.path.relpath(script, path.parent))
        return ""

    return job


# ----------------------------------------------------------------------------- the report
def report(db, out, *, formulation=..., progress: bool = True, playback: bool = True, dpi: int = 110) -> Path:
    """Write the analysis report of a results store (module docstring); returns the page's path.

    Parameters
    ----------
    db : str, Path or ResultStore
        The results database (opened read-only; it must exist).
    out : str or Path
        The output folder (created; files of an earlier report in it are overwritten).
    formulation : Formulation, dict, str or None, optional
        Report only this formulation variant (None: the default one); by default every
        variant the store holds.
    progress : bool
        Show a progress bar (tqdm) on stderr.
    playback : bool
        Write a browser playback page for each best gait and link it.
    dpi : int
        Resolution of the PNG figures.
    """
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo"):
        matplotlib.use("Agg")
    out = check_output_dir(out, create=False)
    if isinstance(db, ResultStore):
        store, own, where = db, False, str(db.path)
    else:
        store, own, where = ResultStore(db, readonly=True), True, str(db)
    try:
        held = store.formulations()
        forms = held if formulation is ... else [make_formulation(formulation)]
        forms = sorted(forms, key=lambda f: (f != DEFAULT, not f.physical, f.label()))
        variants = {f: rf.final_rows(store.points(with_gait=True, formulation=f)) for f in forms}
    finally:
        if own:
            store.close()
    variants = {f: rows for f, rows in variants.items() if rows}
    out = check_output_dir(out)
    page = _Page(out, dpi)
    gaits = _Gaits()
    page.add(_head(where))
    if not variants:
        if held and formulation is not ...:
            page.add(f'<p class="missing">The store holds no points of the formulation '
                     f"<code>{html.escape(make_formulation(formulation).label())}</code>. It holds: "
                     + "; ".join(html.escape(variant_name(f)) for f in held) + ".</p>")
        else:
            page.add(f'<p class="missing">The store <code>{html.escape(where)}</code> holds no points: nothing to '
                     "report. Fill it with <code>pinospine sweep --db …</code> or <code>pinospine search … --db "
                     "…</code>.</p>")
    else:
        page.add("<nav><ul>" + "".join(f'<li><a href="#v-{slug(f)}">{html.escape(variant_name(f))}</a></li>'
                                       for f in variants) + "</ul></nav>")
        every = [r for rows in variants.values() for r in rows]
        stored = rf.models_of(every)
        for pair in rf.back_pairs(every):
            for m in pair:
                if m not in stored:
                    page.add(f'<p class="missing">The store holds no {html.escape(m)} points: the comparison of the '
                             + ("rigid and the articulated back" if pair == rf.MODELS else
                                f"{html.escape(pair[0])} (rigid back) and {html.escape(pair[1])} (spine)")
                             + " needs both models.</p>")
        if len(variants) > 1:
            page.add("<h2>Formulation variants compared</h2>")
            named = {variant_name(f): rows for f, rows in variants.items()}  # a non-physical label says so
            for pair in rf.back_pairs(every):
                page.figure(f"variants{rf.pair_suffix(pair)}.png",
                            lambda pair=pair: rf.plot_variant_comparison(named, pair=pair),
                            f"{pair[1]} / {pair[0]} least cost of transport against speed, and each back's least "
                            "CoT, one line style per formulation variant")
        for f, rows in variants.items():
            _variant_section(page, gaits, f, rows, playback)
    page.run(progress)
    if page.problems:
        page.add('<p class="problem">' + html.escape(f"{len(page.problems)} figure(s) could not be drawn.") + "</p>")
    page.add("</main></body></html>")
    path = out / "index.html"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(page.text(), encoding="utf-8")
    tmp.replace(path)
    return path


_STYLE = """
body { font-family: sans-serif; margin: 0; color: #222; }
main { max-width: 1200px; margin: auto; padding: 1em 2em; }
figure { margin: 1.2em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #444; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.8em 0; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; } td.num { text-align: right; }
th { background: #f0f0f0; }
.nonphys { color: #b00; font-weight: bold; } .missing { color: #a60; font-weight: bold; }
.problem { color: #b00; } .note { color: #666; }
"""


def _head(where: str) -> str:
    from . import __version__

    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    codes = ", ".join(f"<b>{lab}</b> {html.escape(plots.PHASE_NAMES[lab].split(' ', 1)[1])}" for lab in PHASE_LABELS)
    trans = ", ".join(f"<b>{html.escape(v.split(' ', 1)[0])}</b> {html.escape(v.split(' ', 1)[1])}"
                      for v in rf.TRANSITION_NAMES.values())
    return (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>pinospine report: '
            f"{html.escape(Path(where).name)}</title><style>{_STYLE}</style></head><body><main>"
            f"<h1>pinospine analysis report</h1><p>Results store <code>{html.escape(where)}</code>; pinospine "
            f"{html.escape(__version__)}; written {now}. Only the final (optimisation) stage of each point is shown; "
            "figures draw feasible gaits filled and joined, infeasible (complete) ones hollow.</p>"
            f"<p>Phases: {codes}. Transitions: {trans}.</p>")


__all__ = ["RESULT_COLUMNS", "check_output_dir", "report", "results_table", "slug"]
