"""Tracking boards: ``tracking-boards.json`` and ``tracking-runs/<name>.json`` beside the detection
boards, verified and re-evaluated by ``leaderboard add`` / ``check`` like detection runs, through
what ``mvbench eval --track`` runs (:func:`mvbench.tracking.eval_files.evaluate_tracks`), and
rendered below the detection boards in README.md and index.html.

A tracking run file::

    {"format": "mvbench-leaderboard-tracking-run/1", "name", "board",
     "method": {"result_name", "name", "citation", "note", "inputs"}, "command",
     "result": {... the tracking evaluation document ...},
     "result_sha256", "sha256"}          (hashes as for detection runs)

``method.inputs`` says what the tracked detections were made from, as for detection runs
(``leaderboard add --inputs``; :mod:`mvbench.leaderboard.rows`): runs fed ground truth are ranked
in their own section under the board, with the detection boards' helpers and wording.

A board may list ``quoted`` rows (numbers a paper or README states, with the exact citation);
none are listed today (docs/leaderboard.md says what was searched).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from mvbench.errors import FormatError, OutputExistsError, UsageError
from mvbench.leaderboard.derived import check_track_metrics
from mvbench.leaderboard.records import (NAME_RE, get_field, check_free_text, read_json, record_sha256,
                                         sha256_json, slug)
from mvbench.leaderboard.text import code, md, one_line
from mvbench.leaderboard.rows import IMAGES, NOT_STATED, ORACLE_TEXT, oracle_title, split_sections

if TYPE_CHECKING:
    from mvbench.tracking.options import TrackOptions

BOARDS_FILE = "tracking-boards.json"
BOARDS_FORMAT = "mvbench-leaderboard-tracking-boards/1"
RUNS_DIR = "tracking-runs"
RUN_FORMAT = "mvbench-leaderboard-tracking-run/1"
#: Columns shown (percent; IDSW a count) and the sort key.
SHOWN = ("HOTA", "IDF1", "MOTA", "MOTP", "DetA", "AssA", "IDSW")
WITH_CI = ("HOTA", "IDF1", "MOTA", "MOTP", "DetA", "AssA")
SORT_KEY = "HOTA"


@dataclass
class TrackRun:
    path: Path
    record: dict

    @property
    def method(self) -> dict:
        m = self.record["method"]["result_name"]
        return next(x for x in self.record["result"]["methods"] if x["name"] == m)


def load_track_boards(board_dir: Path) -> list[dict]:
    """The tracking boards ([] when the folder has no tracking-boards.json)."""
    p = Path(board_dir) / BOARDS_FILE
    if not p.exists():
        return []
    obj = read_json(p)
    if not isinstance(obj, dict) or obj.get("format") != BOARDS_FORMAT or not isinstance(obj.get("boards"), list):
        raise FormatError(f"expected {{'format': {BOARDS_FORMAT!r}, 'boards': [...]}}", p)
    for i, b in enumerate(obj["boards"]):
        for key, kinds in (("id", (str,)), ("title", (str,)), ("dataset", (str,)), ("split", (str,)),
                           ("frames", (int,)), ("radius_m", (int, float)), ("gt_jumps", (str,)),
                           ("description", (str,)), ("gt_sha256", (dict,)), ("quoted", (list,))):
            get_field(b, key, p, kinds)
    ids = [b["id"] for b in obj["boards"]]
    if len(set(ids)) != len(ids):
        raise FormatError("two tracking boards have the same id", p)
    _check_quoted(obj, p)
    return obj["boards"]


def _check_quoted(obj: dict, p: Path) -> None:
    """Quoted rows (numbers nothing can recompute) are pinned as ``published.csv`` is: the file's
    ``quoted_sha256`` is the canonical hash of every board's ``quoted`` list as reviewed, and each
    row names its method and source in one line (docs/leaderboard.md)."""
    from mvbench.leaderboard.text import one_line
    quoted = [b["quoted"] for b in obj["boards"]]
    got = sha256_json(quoted)
    if obj.get("quoted_sha256") != got:
        raise FormatError(f"the quoted rows hash to {got[:12]}…, but quoted_sha256 records "
                          f"{str(obj.get('quoted_sha256'))[:12]}…: a quoted number or its source changed", p,
                          hint="a quoted row changes only with a reviewed edit of quoted_sha256")
    for b in obj["boards"]:
        for i, q in enumerate(b["quoted"]):
            for key in ("method", "source"):
                if not isinstance(q, dict) or not str(q.get(key) or "").strip():
                    raise FormatError(f"board {b['id']!r}: quoted row {i} names no {key}", p)
                one_line(q[key], f"board {b['id']!r}: quoted row {i}: {key}", p)
            for key in ("note", "inputs"):
                if q.get(key) is not None:
                    one_line(q[key], f"board {b['id']!r}: quoted row {i}: {key}", p)


def validate_track_result(result: Any, path: Path) -> None:
    """The fields a tracking run needs, and numbers that follow from the counts."""
    if not isinstance(result, dict) or result.get("task") != "tracking":
        raise FormatError("not a tracking evaluation document (task 'tracking')", path)
    s = result.get("settings")
    compat = s.get("compat", "strict") if isinstance(s, dict) else "strict"
    if compat != "strict":
        raise UsageError(f"compat mode is {compat!r}: the tracking boards score strict mvbench metrics", path,
                         hint="score with `mvbench eval --track ... --json` without --compat")
    for key, kinds in (("mvbench_version", (str,)), ("command", (str,)), ("settings.dataset", (str,)),
                       ("settings.split", (str,)), ("settings.radius", (int, float)), ("settings.gt_jumps", (str,)),
                       ("gt.sha256", (str,)), ("gt.n_points", (int,)), ("methods", (list,))):
        get_field(result, key, path, kinds)
    from mvbench.leaderboard.settings import check_track_settings
    check_track_settings(result["settings"], path)
    for i, m in enumerate(result["methods"]):
        if not isinstance(m, dict):
            raise FormatError(f"field 'methods.{i}' should be an object", path)
        for key, kinds in (("name", (str,)), ("file", (str,)), ("sha256", (str,)), ("frames", (int,)),
                           ("metrics", (dict,)), ("counts", (dict,))):
            get_field(m, key, path, kinds)
        for key in ("name", "file"):
            one_line(m[key], f"field 'methods.{i}.{key}'", path)
        check_track_metrics(m, path)


def board_mismatches(board: dict, result: dict, m: dict) -> list[str]:
    s, why = result["settings"], []
    if s.get("mask"):                                   # `mvbench eval --track --json` documents say
        why.append("scored inside a mask, the boards score the whole area")
    if s["dataset"] != board["dataset"]:
        why.append(f"dataset is {s['dataset']!r}, the board's is {board['dataset']!r}")
    if s["split"] != board["split"]:
        why.append(f"split is {s['split']!r}, the board's is {board['split']!r}")
    if float(s["radius"]) != float(board["radius_m"]):
        why.append(f"radius is {s['radius']} m, the board's is {board['radius_m']} m")
    if s["gt_jumps"] != board["gt_jumps"]:
        why.append(f"GT jumps {s['gt_jumps']!r}, the board's {board['gt_jumps']!r}")
    if m["frames"] != board["frames"]:
        why.append(f"{m['frames']} frames scored, the board's split has {board['frames']}")
    if result["gt"]["sha256"] not in board["gt_sha256"]:
        why.append(f"GT tracks sha256 {result['gt']['sha256'][:12]}… are not ones the board accepts")
    return why


def _not_compared() -> dict:
    from mvbench.leaderboard.reeval import NOT_COMPARED
    extra = {"": ("gt_changes",), "settings": ("compat", "frames_scored", "track"), "gt": (), "method": ("notes",)}
    return {k: tuple(v) + extra[k] for k, v in NOT_COMPARED.items()}


#: as for detection runs, and fields a tracking document may carry or lack without changing what the
#: board shows (it shows strict-mode results only); documents written before the re-evaluation ran
#: ``evaluate_tracks`` lack the first group
TRACK_NOT_COMPARED = _not_compared()


def track_options(result: dict) -> tuple[list[str], TrackOptions]:
    """(NAME=PATH arguments, :class:`~mvbench.tracking.options.TrackOptions`) a tracking result
    records (:meth:`~mvbench.tracking.options.TrackOptions.from_settings`), paths as recorded:
    what its command line shows (:func:`mvbench.leaderboard.command.track_command`) and, located,
    what its re-evaluation passes to :func:`mvbench.tracking.eval_files.evaluate_tracks`.
    ``gt_jumps``, ``hota`` and ``circular`` are recorded values the command has no option for:
    the re-evaluation gives the command's own, and the comparison refuses any other."""
    from mvbench.tracking.options import TrackOptions

    preds = [f"{m['name']}={m['file']}" for m in result["methods"]]
    return preds, TrackOptions.from_settings(result["settings"], result.get("gt") or {})


def reevaluate_track(result: dict, path: Path, bases: Sequence[Path]) -> dict:
    """The JSON document a fresh ``mvbench eval --track --json`` with the recorded settings
    writes (:func:`mvbench.tracking.eval_files.evaluate_tracks`, as detection's
    :func:`mvbench.leaderboard.reeval.reevaluate` calls ``evaluate_files``)."""
    from dataclasses import replace

    from mvbench.errors import MvbenchError
    from mvbench.leaderboard.reeval import need_file
    from mvbench.tracking.eval_files import evaluate_tracks

    _, opts = track_options(result)
    preds = [f"{m['name']}={need_file(m['file'], 'track file', bases, path)}" for m in result["methods"]]
    here = {}                            # every recorded path located here ($MVBENCH_DATA expanded)
    if opts.root is not None:
        here["root"] = need_file(opts.root, "dataset folder", bases, path)
    if opts.gt is not None:
        here["gt"] = need_file(opts.gt, "GT track file", bases, path)
    try:
        return evaluate_tracks(preds, replace(opts, **here), command=result["command"]).document()
    except MvbenchError as e:
        raise FormatError(f"re-evaluation with the recorded settings fails: {e}", path) from None


def verify_track(result: dict, path: Path, bases: Sequence[Path]) -> None:
    """Re-run the recorded tracking evaluation; every field must match (the version, settings,
    metrics, counts, CIs), but those of :data:`TRACK_NOT_COMPARED`."""
    from mvbench.leaderboard.reeval import compare

    compare(result, reevaluate_track(result, path, bases), path, TRACK_NOT_COMPARED)


def load_track_run(path: Path) -> TrackRun:
    path = Path(path)
    rec = read_json(path)
    if not isinstance(rec, dict) or rec.get("format") != RUN_FORMAT:
        raise FormatError(f"expected a {RUN_FORMAT!r} run file", path)
    for key, kinds in (("name", (str,)), ("board", (str,)), ("method.result_name", (str,)), ("method.name", (str,)),
                       ("result", (dict,)), ("result_sha256", (str,)), ("sha256", (str,))):
        get_field(rec, key, path, kinds)
    check_free_text(rec, path)
    if rec["name"] != path.stem:
        raise FormatError(f"run name {rec['name']!r} does not match the file name", path)
    if sha256_json(rec["result"]) != rec["result_sha256"] or record_sha256(rec) != rec["sha256"]:
        raise FormatError("hash mismatch: the run file was edited after it was added", path,
                          hint="re-create it with `mvbench leaderboard add RESULT.json --force`")
    validate_track_result(rec["result"], path)
    if not any(m["name"] == rec["method"]["result_name"] for m in rec["result"]["methods"]):
        raise FormatError(f"method {rec['method']['result_name']!r} is not in the result", path)
    from mvbench.leaderboard.command import check_command, track_command
    check_command(rec, track_command(rec["result"]), path)
    return TrackRun(path, rec)


def load_track_runs(board_dir: Path, boards: list[dict]) -> list[TrackRun]:
    """Every tracking run (sorted by name), verified, each on a board it still fits."""
    d = Path(board_dir) / RUNS_DIR
    runs = [load_track_run(p) for p in sorted(d.glob("*.json"))] if d.is_dir() else []
    by_id = {b["id"]: b for b in boards}
    for r in runs:
        if r.record["board"] not in by_id:
            raise FormatError(f"names tracking board {r.record['board']!r}, which {BOARDS_FILE} does not define", r.path)
        why = board_mismatches(by_id[r.record["board"]], r.record["result"], r.method)
        if why:
            raise FormatError(f"no longer fits board {r.record['board']!r}: " + "; ".join(why), r.path)
    return runs


def add_track(result: dict, path: Path, board_dir: Path, board=None, method=None, name=None, label=None,
              citation: str = "", note: str = "", force: bool = False, inputs: str = IMAGES) -> list[Path]:
    """``leaderboard add`` for a tracking document: validate, re-hash the inputs, pick the board,
    re-evaluate, write ``tracking-runs/<name>.json`` (``inputs``: what the detections were made from)."""
    from mvbench.fileio import sha256_file, write_json
    from mvbench.leaderboard.reeval import need_file

    from mvbench.leaderboard.provenance import portable_result, refuse_machine_paths

    validate_track_result(result, path)
    repo = Path(board_dir).absolute().parent
    portable = portable_result(result, repo)
    refuse_machine_paths(portable, path, repo)
    from mvbench.leaderboard.command import track_command
    portable["command"] = track_command(portable)     # shown: rebuilt from the settings, never as given
    boards = load_track_boards(board_dir)
    existing = load_track_runs(board_dir, boards)
    bases = (path.parent, Path(board_dir).parent)
    methods = [m for m in result["methods"] if method is None or m["name"] == method]
    if not methods:
        raise UsageError(f"no method {method!r} in the result", path)
    if (name is not None or label is not None) and len(methods) > 1:
        raise UsageError("--name/--label name one method, but the result has several", path, hint="pick one with --method")
    planned = []
    for m in methods:
        got = sha256_file(need_file(m["file"], f"method {m['name']!r}'s file", bases, path))
        if got != m["sha256"]:
            raise FormatError(f"method {m['name']!r}: {m['file']} now hashes to {got[:12]}…, the result records "
                              f"{m['sha256'][:12]}…", path, hint="re-run the evaluation")
        fits = [b for b in boards if (board is None or b["id"] == board) and not board_mismatches(b, result, m)]
        if len(fits) != 1:
            near = [b for b in boards if board is None or b["id"] == board]
            why = "; ".join(board_mismatches(near[0], result, m)) if near else f"no tracking board {board!r}"
            raise UsageError(f"method {m['name']!r} fits {'no' if not fits else 'several'} tracking board(s): {why}", path)
        b = fits[0]
        run_name = name or slug(f"{label or m['name']}-{b['id']}")
        if not NAME_RE.match(run_name):
            raise UsageError(f"run name {run_name!r}: use lower-case letters, digits, '.', '_' and '-'", path)
        target = Path(board_dir) / RUNS_DIR / f"{run_name}.json"
        for r in existing:
            if r.record["board"] == b["id"] and r.method["sha256"] == m["sha256"] and r.path != target:
                raise UsageError(f"duplicate: {r.path} already holds these tracks on board {b['id']!r}", path)
        if target.exists() and not force:
            raise OutputExistsError("a run of this name exists", target, hint="pass --name or --force")
        rec = {"format": RUN_FORMAT, "name": run_name, "board": b["id"],
               "method": {"result_name": m["name"], "name": label or m["name"], "citation": citation, "note": note,
                          "inputs": inputs},
               "command": portable["command"], "result": portable, "result_sha256": sha256_json(portable)}
        rec["sha256"] = record_sha256(rec)
        planned.append((target, rec))
    verify_track(result, path, bases)
    written = [write_json(t, rec, force=True, parents=True) for t, rec in planned]
    for t in written:
        load_track_run(t)
    return written


def track_problems(board_dir: Path) -> list[str]:
    """One line per tracking run a fresh evaluation does not reproduce (or cannot re-run)."""
    from mvbench.errors import MvbenchError

    d = Path(board_dir)
    problems, done = [], {}
    for r in load_track_runs(d, load_track_boards(d)):
        key = r.record["result_sha256"]
        if key not in done:
            try:
                verify_track(r.record["result"], r.path, (d.parent, r.path.parent))
                done[key] = None
            except MvbenchError as e:
                done[key] = str(e)
        if done[key] is not None:
            problems.append(done[key] if done[key].startswith(str(r.path)) else f"{r.path}: {done[key]}")
    return problems


def collect_tracking(board_dir: Path) -> tuple[list[dict], list[TrackRun]]:
    boards = load_track_boards(board_dir)
    return boards, load_track_runs(board_dir, boards)


# ---------------------------------------------------------------------------------------------
# rendering (below the detection boards)
# ---------------------------------------------------------------------------------------------
def _rows(board: dict, runs: list[TrackRun]) -> list[dict]:
    """Quoted rows and runs of one board, best HOTA first (missing values last, then by name)."""
    rows = [{"method": q["method"], "provenance": "quoted", "metrics": q.get("metrics", {}), "ci": {},
             "source": q.get("source", ""), "note": q.get("note", ""), "inputs": q.get("inputs") or IMAGES}
            for q in board["quoted"]]
    for r in runs:
        if r.record["board"] == board["id"]:
            m = r.method
            rows.append({"method": r.record["method"]["name"], "provenance": "computed", "metrics": m["metrics"],
                         "ci": m.get("ci") or {}, "source": f"{RUNS_DIR}/{r.path.name}",
                         "note": r.record["method"].get("note", ""),
                         "inputs": r.record["method"].get("inputs") or NOT_STATED, "run": r})

    def key(x):
        v = x["metrics"].get(SORT_KEY)
        return (v is None, -(v or 0.0), x["method"])
    return sorted(rows, key=key)


def _cell(row: dict, k: str) -> str:
    v = row["metrics"].get(k)
    if v is None:
        return "–"
    if k == "IDSW":
        return str(int(v))
    ci = row["ci"].get(k) if k in WITH_CI else None
    return f"{v:.1f} ({ci[0]:.1f}–{ci[1]:.1f})" if ci and ci[0] is not None else f"{v:.1f}"


def _run_line(r: TrackRun, text=str, literal=lambda s: f"`{s}`") -> str:
    """One computed run's counts, CI and hashes; ``text`` / ``literal`` escape free text and file
    names for the output (Markdown: :func:`md`, :func:`code`)."""
    m, s, res = r.method, r.record["result"]["settings"], r.record["result"]
    c = m["counts"]
    return (f"{text(r.record['method']['name'])}: {m['frames']} frames; GT {c['num_objects']} rows, predictions "
            f"{c['num_predictions']}; IDTP {c['IDTP']}, switches {c['num_switches']}, misses {c['num_misses']}, "
            f"false positives {c['num_false_positives']}; {s['ci']:g} % CI from {s['bootstrap']} resamples, blocks of "
            f"{s['block']} frames{' (circular)' if s.get('circular') else ''}, seed {s['seed']}; tracks "
            f"{literal(m['file'].rsplit('/', 1)[-1])} sha256 {m['sha256'][:12]}…, GT tracks sha256 {res['gt']['sha256'][:12]}…; "
            f"mvbench {text(res['mvbench_version'])}")


def _sections(board: dict, runs: list[TrackRun]) -> tuple[list[dict], list[dict]]:
    """(rows of methods fed no ground truth, rows fed ground truth), each best HOTA first."""
    return split_sections(_rows(board, runs), inputs=lambda row: row["inputs"])


def _md_table(rows: list[dict], link_root: str) -> list[str]:
    L = ["| # | method | " + " | ".join(SHOWN) + " | provenance | inputs | source |",
         "|--:|---|" + "--:|" * len(SHOWN) + "---|---|---|"]
    for i, row in enumerate(rows, 1):
        src = row["source"] if row["provenance"] == "quoted" else f"[{row['source']}]({link_root}{row['source']})"
        name = md(row["method"]) + (f" ({md(row['note'])})" if row["note"] else "")
        L.append(f"| {i} | {name} | " + " | ".join(_cell(row, k) for k in SHOWN)
                 + f" | {row['provenance']} | {md(row['inputs'])} | {src} |")
    return L + [""]


def render_track_markdown(boards: list[dict], runs: list[TrackRun], link_root: str = "") -> list[str]:
    """README.md lines of the tracking boards ([] without boards)."""
    if not boards:
        return []
    L = ["# Tracking", "",
         "Multiview pedestrian tracking on the ground plane, scored by mvbench's tracking metrics (CLEAR MOT "
         "and identity as py-motmetrics, HOTA as TrackEval; docs/tracking.md). Best first by **HOTA**; in "
         "parentheses the block bootstrap interval over frames (docs/tracking.md, Statistics). Computed runs are the reference "
         "tracker (`mvbench track`) on released or mvbench-made detections, tracks committed under "
         "`predictions/`, re-evaluated by `mvbench leaderboard check`. The inputs column says what the "
         "detections were made from; runs fed ground truth are ranked in their own section under each board.", ""]
    for b in boards:
        main, oracle = _sections(b, runs)
        L += [f'<a id="{b["id"]}"></a>', "", f"## {b['title']}", "", b["description"], "",
              f"Split `{b['split']}`: {b['frames']} frames; match radius {b['radius_m']:g} m; GT ids split at "
              f"jumps: {b['gt_jumps']}.", ""]
        if not main and not oracle:
            L += ["No entries yet.", ""]
            continue
        L += _md_table(main, link_root)
        if oracle:
            L += [f"### {oracle_title(b['title'])}", "", ORACLE_TEXT, ""] + _md_table(oracle, link_root)
        computed = [row["run"] for row in main + oracle if "run" in row]
        if computed:
            L += ["Computed runs:", ""]
            for r in computed:
                L += [f"- {_run_line(r, md, code)}.  ", f"  {code(r.record['command'])}"]
            L.append("")
    return L


def _escape(s) -> str:
    import html
    return html.escape(str(s), quote=True)


def _html_table(board_id: str, table_id: str, rows: list[dict], link_root: str) -> list[str]:
    e = _escape
    P = [f'<table class="lb" id="{e(table_id)}">', "<thead><tr>", '<th data-key="rank" data-type="num">#</th>',
         '<th data-key="method" data-type="text">method</th>']
    P += [f'<th data-key="{k}" data-type="num">{k}</th>' for k in SHOWN]
    P += ['<th data-key="provenance" data-type="text">provenance</th>',
          '<th data-key="inputs" data-type="text">inputs</th>',
          '<th data-key="source" data-type="text">source</th>', "</tr></thead>", "<tbody>"]
    for i, row in enumerate(rows, 1):
        cells = "".join(f'<td class="num" data-v="{e(row["metrics"].get(k, ""))}">{e(_cell(row, k))}</td>'
                        for k in SHOWN)
        src = (e(row["source"]) if row["provenance"] == "quoted"
               else f'<a class="run" href="{e(link_root + row["source"])}">{e(row["source"])}</a>')
        note = f'<br><small class="note">{e(row["note"])}</small>' if row["note"] else ""
        P.append(f'<tr class="{row["provenance"]}" data-board="{e(board_id)}"><td class="num" data-v="{i}">{i}</td>'
                 f'<td data-v="{e(row["method"].lower())}">{e(row["method"])}{note}</td>{cells}'
                 f'<td><span class="tag {row["provenance"]}">{row["provenance"]}</span></td>'
                 f'<td>{e(row["inputs"])}</td><td>{src}</td></tr>')
    return P + ["</tbody>", "</table>"]


def render_track_html(boards: list[dict], runs: list[TrackRun], link_root: str = "") -> str:
    """index.html section of the tracking boards ('' without boards)."""
    e = _escape
    if not boards:
        return ""
    P = ["<h1>Tracking</h1>", '<p class="meta">Multiview pedestrian tracking on the ground plane (CLEAR MOT and '
         'identity as py-motmetrics, HOTA as TrackEval). Best HOTA first; under each value the bootstrap interval. '
         'The inputs column says what the detections were made from; runs fed ground truth are ranked in their '
         'own table under each board.</p>']
    for b in boards:
        main, oracle = _sections(b, runs)
        P += [f'<h2 id="{e(b["id"])}">{e(b["title"])}</h2>', f'<p class="board">{e(b["description"])}</p>']
        if not main and not oracle:
            P.append("<p>No entries yet.</p>")
            continue
        P += _html_table(b["id"], f"table-{b['id']}", main, link_root)
        if oracle:
            P += [f'<h3 id="{e(b["id"])}-gt-inputs">{e(oracle_title(b["title"]))}</h3>',
                  f'<p class="board">{e(ORACLE_TEXT)}</p>']
            P += _html_table(b["id"], f"table-{b['id']}-gt-inputs", oracle, link_root)
        computed = [row["run"] for row in main + oracle if "run" in row]
        if computed:
            P.append(f'<details class="runs"><summary>{len(computed)} computed run(s): commands, counts, hashes</summary><ul>')
            P += [f"<li>{e(_run_line(r))}<br><code>{e(r.record['command'])}</code></li>" for r in computed]
            P.append("</ul></details>")
    return "\n".join(P)
