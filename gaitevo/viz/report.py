"""A run's report as one self-contained HTML page (and a sweep's comparison page).

:func:`run_page` turns plain data (the export's front rows, the run's
metrics, its config, the robustness table and the files the export wrote)
into one HTML file that works offline from the file system: images and the
walker's video are embedded (``data:`` URIs), the front and the curves are
inline SVG with a tooltip on every point, and a few lines of script only
mark what the browser rendered (``data-rendered`` on each section and, once
the video's metadata loads, ``data-video-s`` on the body), which the browser
test reads. :func:`sweep_page` compares a sweep's members.
"""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path

CSS = """
body{font:15px/1.45 system-ui,sans-serif;margin:0 auto;max-width:1100px;padding:0 18px 40px;
color:#222}
h1{font-size:24px;margin:18px 0 4px}h2{font-size:19px;margin:26px 0 8px;border-bottom:1px solid
#ddd}
table{border-collapse:collapse;font-size:13px}td,th{padding:2px 8px;border-bottom:1px solid #eee;
text-align:right}th{background:#f6f6f6}td:first-child,th:first-child{text-align:left}
.lead{color:#555}.kv td{text-align:left}img{max-width:100%}video{max-width:100%;background:#000}
pre{background:#f6f6f6;padding:8px;overflow:auto;font-size:12px}.scroll{max-height:360px;
overflow:auto}svg text{font:11px system-ui,sans-serif}.best{background:#fff6d5}
"""

SCRIPT = """
window.addEventListener('load', function () {
  document.querySelectorAll('section').forEach(function (s) {
    s.dataset.rendered = s.getBoundingClientRect().height > 0 ? 'yes' : 'no'; });
  document.body.dataset.points = document.querySelectorAll('#front svg circle').length;
  document.body.dataset.curves = document.querySelectorAll('#progress svg polyline').length;
  document.body.dataset.loaded = 'yes';
});
document.querySelectorAll('video').forEach(function (v) {
  function seen() {  // the browser decoded the video's metadata
    document.body.dataset.videoS = v.duration.toFixed(2);
    document.body.dataset.videoSize = v.videoWidth + 'x' + v.videoHeight; }
  v.addEventListener('loadedmetadata', seen);
  if (v.readyState >= 1) { seen(); }  // it may have loaded before this script ran
  v.addEventListener('error', function () { document.body.dataset.videoError = 'yes'; });
});
"""

MIME = {".png": "image/png", ".mp4": "video/mp4", ".webm": "video/webm", ".gif": "image/gif"}


def esc(x) -> str:
    return html.escape(str(x), quote=True)


def data_uri(path) -> str:
    p = Path(path)
    return f"data:{MIME[p.suffix.lower()]};base64," + base64.b64encode(p.read_bytes()).decode()


def fmt(v, digits: int = 3) -> str:
    if isinstance(v, bool) or v is None:
        return "-" if v is None else ("yes" if v else "no")
    if isinstance(v, float):
        return "-" if not math.isfinite(v) else f"{v:.{digits}g}" if abs(v) >= 1e4 \
            else f"{v:.{digits}f}"
    return str(v)


def table(rows: list[dict], cols: list[tuple[str, str]], mark=None) -> str:
    """An HTML table of ``rows`` with ``cols`` = (key, header); ``mark(row)`` highlights."""
    head = "".join(f"<th>{esc(h)}</th>" for _, h in cols)
    body = []
    for r in rows:
        cls = ' class="best"' if mark and mark(r) else ""
        body.append(f"<tr{cls}>" + "".join(f"<td>{esc(fmt(r.get(k)))}</td>" for k, _ in cols)
                    + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


def _ticks(lo: float, hi: float, n: int = 5) -> list[float]:
    if hi <= lo:
        return [lo]
    step = 10 ** math.floor(math.log10((hi - lo) / n))
    for m in (1, 2, 5, 10):
        if (hi - lo) / (m * step) <= n:
            step *= m
            break
    first = math.ceil(lo / step) * step
    return [first + i * step for i in range(int((hi - first) / step + 1e-9) + 1)]


def svg_plot(series: list[dict], xlabel: str, ylabel: str, w: int = 520, h: int = 300) -> str:
    """An inline SVG chart. Each series: ``x``, ``y`` lists, ``label``, ``color``,
    ``kind`` ("line" or "points"), and for points ``tips`` (one text a point)."""
    xs = [v for s in series for v in s["x"] if math.isfinite(v)] or [0.0]
    ys = [v for s in series for v in s["y"] if math.isfinite(v)] or [0.0]
    x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
    if x1 == x0:
        x1 = x0 + 1.0
    if y1 == y0:
        y1 = y0 + 1.0
    px, py = x1 - x0, y1 - y0
    x0, x1, y0, y1 = x0 - 0.04 * px, x1 + 0.04 * px, y0 - 0.06 * py, y1 + 0.06 * py
    L, R, T, B = 58, 12, 12, 40

    def X(v):
        return L + (v - x0) / (x1 - x0) * (w - L - R)

    def Y(v):
        return h - B - (v - y0) / (y1 - y0) * (h - T - B)

    out = [f'<svg width="{w}" height="{h}" viewBox="0 0 {w} {h}" role="img">',
           f'<rect x="{L}" y="{T}" width="{w - L - R}" height="{h - T - B}" fill="#fafafa" '
           'stroke="#ccc"/>']
    for t in _ticks(x0, x1):
        out.append(f'<line x1="{X(t):.1f}" x2="{X(t):.1f}" y1="{T}" y2="{h - B}" stroke="#eee"/>'
                   f'<text x="{X(t):.1f}" y="{h - B + 14}" text-anchor="middle">{t:g}</text>')
    for t in _ticks(y0, y1):
        out.append(f'<line x1="{L}" x2="{w - R}" y1="{Y(t):.1f}" y2="{Y(t):.1f}" stroke="#eee"/>'
                   f'<text x="{L - 5}" y="{Y(t) + 4:.1f}" text-anchor="end">{t:g}</text>')
    out.append(f'<text x="{(L + w - R) / 2}" y="{h - 6}" text-anchor="middle">{esc(xlabel)}'
               f'</text><text transform="translate(13 {(T + h - B) / 2}) rotate(-90)" '
               f'text-anchor="middle">{esc(ylabel)}</text>')
    for i, s in enumerate(series):
        pts = [(X(a), Y(b)) for a, b in zip(s["x"], s["y"]) if math.isfinite(a) and
               math.isfinite(b)]
        c = s.get("color", "#1f77b4")
        if s.get("kind", "line") == "line":
            d = " ".join(f"{a:.1f},{b:.1f}" for a, b in pts)
            out.append(f'<polyline points="{d}" fill="none" stroke="{c}" stroke-width="1.6"/>')
        else:
            tips = s.get("tips") or [""] * len(pts)
            for (a, b), tip in zip(pts, tips):
                out.append(f'<circle cx="{a:.1f}" cy="{b:.1f}" r="{s.get("r", 4)}" fill="{c}" '
                           f'fill-opacity="0.8"><title>{esc(tip)}</title></circle>')
        out.append(f'<text x="{L + 8}" y="{T + 14 + 14 * i}" fill="{c}">{esc(s["label"])}'
                   '</text>')
    out.append("</svg>")
    return "".join(out)


def section(sid: str, title: str, body: str) -> str:
    return f'<section id="{sid}"><h2>{esc(title)}</h2>{body}</section>'


def page(title: str, lead: str, sections: list[str]) -> str:
    return ("<!doctype html><html lang='en'><head><meta charset='utf-8'>"
            f"<title>{esc(title)}</title><style>{CSS}</style></head><body>"
            f"<h1>{esc(title)}</h1><p class='lead'>{lead}</p>{''.join(sections)}"
            f"<script>{SCRIPT}</script></body></html>")


FRONT_COLS = [("solution", "solution"), ("duration_s", "walked (s)"),
              ("walk_share", "worlds walked"), ("mean_correction_rad", "correction (rad)"),
              ("distance_m", "distance (m)"), ("heading_deg", "heading (deg)"),
              ("lateral_m", "sideways (m)"), ("human_likeness", "human-likeness"),
              ("run_walking_time_s", "run's score (s)"), ("on_front", "on front")]


def _src(d: dict, path) -> str:
    """A picture's or video's ``src``: its bytes in the page, or with ``d["embed"]``
    false the file's name, for a page kept beside its files."""
    return data_uri(path) if d.get("embed", True) else esc(Path(path).name)


def run_page(d: dict) -> str:
    """The run report. ``d``: ``name``, ``lead`` (HTML), ``summary`` (key-value
    pairs), ``config_yaml``, ``rows`` (front rows), ``best`` (solution),
    ``metrics`` (per generation), ``robustness`` (dict or None), ``similarity``
    (dict or None), ``images`` {caption: path}, ``video`` (path or None),
    ``commands`` (list of str), ``embed`` (the pictures and video in the page, the
    default, or linked to their files beside it)."""
    rows, best = d["rows"], d["best"]
    rob = d.get("robustness")
    tips = []
    for r in rows:
        t = [f"solution {r['solution']}", f"walked {r['duration_s']:.2f} s "
             f"({100 * r['walk_share']:.0f} % of worlds)",
             f"correction {r['mean_correction_rad']:.3f} rad",
             f"distance {r['distance_m']:.2f} m", f"heading {r['heading_deg']:+.1f} deg"]
        if r.get("human_likeness") is not None:
            t.append(f"human-likeness {r['human_likeness']:.0f}")
        if rob and rob["solution"] == r["solution"]:
            t.append("robustness: " + ", ".join(f"{k} {100 * v['walk_share']:.0f} %"
                                                for k, v in rob["kinds"].items()))
        sim = d.get("similarity")
        if sim and sim.get("solution") == r["solution"]:
            t.append("similarity: " + ", ".join(f"{k} {fmt(v)}"
                                                for k, v in sim.get("summary", {}).items()))
        tips.append("\n".join(t))
    on = [i for i, r in enumerate(rows) if r["on_front"]]
    off = [i for i, r in enumerate(rows) if not r["on_front"]]
    front = svg_plot(
        [{"x": [rows[i]["mean_correction_rad"] for i in idx],
          "y": [rows[i]["duration_s"] for i in idx], "tips": [tips[i] for i in idx],
          "label": label, "color": color, "kind": "points"}
         for idx, label, color in ((on, "re-simulated front", "#1f77b4"),
                                   (off, "dominated when re-simulated", "#aaaaaa")) if idx]
        + [{"x": [rows[best]["mean_correction_rad"]], "y": [rows[best]["duration_s"]],
            "tips": [tips[best]], "label": f"best walker (solution {best})", "color": "#d62728",
            "kind": "points", "r": 6}],
        "mean correction (rad) - less is more human", "time walked (s)", w=640, h=360)
    secs = [section("summary", "Summary", "<table class='kv'>" + "".join(
        f"<tr><td>{esc(k)}</td><td>{esc(v)}</td></tr>" for k, v in d["summary"]) + "</table>")]
    secs.append(section("front", "Pareto front", front + "<p>Hover a point for its numbers. "
                        "Every value is from a native MuJoCo re-simulation in the run's own "
                        "episode settings.</p><div class='scroll'>"
                        + table(rows, FRONT_COLS, lambda r: r["solution"] == best)
                        + "</div>"))
    if d.get("video"):
        secs.append(section("video", f"The walker (solution {best}), real time",
                            f"<video controls muted loop preload='auto' "
                            f"src='{_src(d, d['video'])}'></video>"))
    for cap, p in d.get("images", {}).items():
        secs.append(section("img-" + Path(p).stem.replace("_", "-"), cap,
                            f"<img alt='{esc(cap)}' src='{_src(d, p)}'>"))
    if rob:
        rr = [{"kind": k, "walked": f"{100 * v['walk_share']:.0f} %",
               "mean time (s)": v["duration_s"], "distance (m)": v["distance_m"],
               "falls": len(v["falls"])} for k, v in rob["kinds"].items()]
        note = rob.get("push_note")
        secs.append(section("robustness", f"Robustness of solution {rob['solution']} "
                            f"({rob['trials']} worlds a kind)",
                            table(rr, [(k, k) for k in rr[0]])
                            + (f"<p>{esc(note)}</p>" if note else "")))
    if d.get("similarity"):
        sim = d["similarity"]
        body = ""
        hl = sim.get("human_likeness")
        if hl is not None:
            body += (f"<p><b>Human-likeness {hl:.0f} of 100</b> (100: the human's own walk; "
                     "71: every feature one tolerance off; the formula is in "
                     "<code>gaitevo.objectives.gait</code>).</p>")
        gr = [{"feature": k, "robot": v.get("robot"), "human": v.get("human"),
               "tolerance": v.get("tolerance"), "z": v.get("z")}
              for k, v in (sim.get("gait") or {}).items()]
        if gr:
            body += table(gr, [(k, k) for k in gr[0]])
        tr = [{"target": t["target"], "robot": t["ratio"] if t["ratio"] is not None
               else t["robot"], "met": {True: "yes", False: "no", None: "-"}[t["met"]]}
              for t in sim.get("targets", ())]
        if tr:
            body += "<h3>Targets</h3>" + table(tr, [(k, k) for k in tr[0]])
        if sim.get("limits"):
            body += "<h3>What the robot cannot reach</h3><ul>" + "".join(
                f"<li>{esc(lim['note'])}</li>" for lim in sim["limits"]) + "</ul>"
        sr = [{"measure": k, "robot": v.get("robot"), "human": v.get("human"),
               "unit": v.get("unit", "")} for k, v in sim.get("metrics", {}).items()]
        if sr:
            body += "<h3>Clinical measures, stride by stride</h3>" + table(
                sr, [(k, k) for k in sr[0]])
        if body:
            secs.append(section("similarity", "Gait similarity to the human capture", body))
    m = d.get("metrics") or []
    if m:
        g = [r["generation"] for r in m]
        curves = svg_plot([{"x": g, "y": [r["hypervolume"] for r in m], "label": "hypervolume",
                            "color": "#2ca02c"}], "generation", "hypervolume")
        walk = svg_plot([{"x": g, "y": [r["best_duration_s"] for r in m],
                          "label": "best walking time", "color": "#1f77b4"},
                         {"x": g, "y": [r.get("horizon_s", float("nan")) for r in m],
                          "label": "curriculum horizon", "color": "#ff7f0e"}],
                        "generation", "seconds")
        hl = [r.get("human_likeness") for r in m]
        if any(v is not None and v == v for v in hl):
            walk += svg_plot([{"x": g, "y": [float("nan") if v is None else v for v in hl],
                               "label": "human-likeness of the generation's longest walker",
                               "color": "#9467bd"}], "generation", "human-likeness (0-100)")
        secs.append(section("progress", "Progress over generations", curves + walk))
    secs.append(section("config", "Config", f"<pre>{esc(d['config_yaml'])}</pre>"))
    secs.append(section("reproduce", "Reproduce and take it with you",
                        "<pre>" + esc("\n".join(d["commands"])) + "</pre>"))
    return page(d["name"], d["lead"], secs)


def sweep_page(name: str, members: list[dict], title: str | None = None) -> str:
    """A sweep's comparison: one row per member (``label``, numbers, ``report``:
    a relative link to its run report or None) and a chart of each member's
    best walking time over generations (``curve``: (generations, seconds));
    ``title``: the page's (default ``sweep NAME``)."""
    cols = [k for k in members[0] if k not in ("report", "curve")] if members else []
    rows = []
    for r in members:
        rr = dict(r)
        rows.append(rr)
    body = table(rows, [(k, k) for k in cols])
    links = "".join(f"<li><a href='{esc(r['report'])}'>{esc(r['label'])}</a></li>"
                    for r in members if r.get("report"))
    colors = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
              "#7f7f7f", "#bcbd22", "#17becf"]
    chart = svg_plot([{"x": r["curve"][0], "y": r["curve"][1], "label": r["label"],
                       "color": colors[i % len(colors)]}
                      for i, r in enumerate(members) if r.get("curve")],
                     "generation", "best walking time (s)", w=700, h=360)
    secs = [section("members", "Members", body),
            section("progress", "Best walking time over generations", chart)]
    if links:
        secs.append(section("reports", "Member reports", f"<ul>{links}</ul>"))
    return page(title or f"sweep {name}", f"{len(members)} members", secs)
