"""The README's promises, and the docs' (docs/**/*.md): their commands run or parse as written,
their flags exist, their snippets run or parse, their case files are valid, their links resolve.

The README's main job and Python snippet run (the simulations are ``slow``); every fenced block of
the docs parses (``python``: ``ast``; ``toml``: ``tomllib`` and the case-file reader; ``bash``: the
CLI's parser; ``text``: the flags of its usage lines).  Only what needs NGSolve is skipped without
the ``fem`` extra.
"""

from __future__ import annotations

import ast
import contextlib
import importlib.util
import io
import json
import math
import re
import shlex
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import pytest
from simulation_stub import stub_simulation

import growshell
from growshell.case import parse_case
from growshell.cli.main import SUBCOMMANDS, build_parser, main

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
#: every page: README.md and docs/**/*.md, by path relative to the repository
PAGES = {"README.md": README, **{p.relative_to(ROOT).as_posix(): p.read_text()
                                 for p in sorted((ROOT / "docs").rglob("*.md"))}}
HAVE_NGSOLVE = importlib.util.find_spec("ngsolve") is not None

#: a fenced block, at the start of a line or indented in a list item; its closing fence as indented
FENCE = re.compile(r"^(?P<indent>[ \t]*)```(?P<language>[\w-]*)[ \t]*\n(?P<body>.*?)\n(?P=indent)```[ \t]*$",
                   re.M | re.S)


def _fenced(text: str) -> list[tuple[str, str]]:
    """``(language, body)`` of every fenced block of ``text``, the body dedented."""
    return [(m["language"], textwrap.dedent(m["indent"] + m["body"])) for m in FENCE.finditer(text)]


def _blocks(language: str, text: str = README) -> list[str]:
    return [body for lang, body in _fenced(text) if lang == language]


def _doc_blocks(language: str) -> list[tuple[str, str]]:
    """``(page, body)`` of every ``language`` block of every page."""
    return [(page, body) for page, text in PAGES.items() for body in _blocks(language, text)]


def _growshell_commands(block: str) -> list[list[str]]:
    """The arguments of every ``growshell`` command of a bash block (``&&`` chains split)."""
    commands = []
    for line in block.splitlines():
        for step in line.split("&&"):
            words = shlex.split(step, comments=True)
            if words and Path(words[0]).name == "growshell":
                commands.append(words[1:])
    return commands


def _main_job_steps() -> list[list[str]]:
    return _growshell_commands(_blocks("bash")[0])


# ------------------------------------------------------------------------------ the two commands
def test_set_up_is_two_commands_of_one_line_each():
    assert [len(block.splitlines()) for block in _blocks("bash")] == [1, 1]
    assert [step[0] for step in _main_job_steps()] == ["demo"]


def test_ci_runs_the_readme_test_command_then_the_slow_tests():
    test_command = _blocks("bash")[1].strip()
    assert test_command.endswith("python -m pytest -q")
    ci = (ROOT / ".ci" / "run").read_text()
    assert test_command in ci
    assert ci.index(test_command) < ci.index('-m slow')


def test_default_selection_leaves_out_the_slow_tests():
    text = (ROOT / "pyproject.toml").read_text()
    (addopts,) = re.findall(r"^addopts = (.*)$", text, flags=re.M)
    assert '-m "not slow"' in addopts


def _written_by_the_main_job() -> list[str]:
    """The paths the README says the main job writes (``runs/demo/...``)."""
    (out,) = {argv[argv.index("--out") + 1] for argv in _main_job_steps()}
    found = re.findall(rf"`({re.escape(out)}/[^`]*)`", README)
    assert found, f"the README says nothing of what {out} holds"
    return found


def test_main_job_designs_as_written(tmp_path, monkeypatch):
    """The first command's ``growshell demo`` in a fresh directory, the simulation stubbed
    (``simulation_stub``): the case file and the design it writes, and what the README says of them."""
    monkeypatch.chdir(tmp_path)
    given = stub_simulation(monkeypatch)
    for argv in _main_job_steps():
        assert main(["-q", *argv]) == 0, argv
    summary = json.loads((tmp_path / "runs" / "demo" / "design" / "summary.json").read_text())
    assert summary["passed"] is True and summary["case"] == "sweet-melon"
    assert (tmp_path / "runs" / "demo" / "sweet-melon.toml").read_text() == growshell.bundled_examples()["sweet-melon"]
    assert [d.case.name for d in given] == ["sweet-melon"]
    for path in _written_by_the_main_job():
        assert (tmp_path / path).exists(), path


@pytest.mark.slow
@pytest.mark.needs_ngsolve
def test_main_job_simulates_as_written(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for argv in _main_job_steps():
        assert main(["-q", *argv]) == 0, argv
    # the grown sphere of radius 4: within 0.01 % of its bounding-box diagonal (issue target)
    simulation = json.loads((tmp_path / "runs" / "demo" / "fem" / "simulation.json").read_text())
    assert simulation["final"]["converged"] and simulation["passed"] is True
    assert simulation["shape_error"]["rms"] < 1e-4 and simulation["growth"]["kind"] == "exact"  # read back
    for path in _written_by_the_main_job():
        assert (tmp_path / path).exists(), path


# --------------------------------------------------------------------------------- commands, flags
def _options(parser) -> set[str]:
    found = set()
    for action in parser._actions:
        found |= set(action.option_strings)
        for sub in getattr(action, "choices", None) or {}:
            if hasattr(action.choices[sub], "_actions"):
                found |= {f"{sub} {o}" for o in _options(action.choices[sub])}
    return found


def _usage_lines(text: str) -> list[str]:
    """The ``growshell ...`` lines of a usage block, each with its indented continuation lines."""
    lines = []
    for line in text.splitlines():
        if line.startswith("growshell "):
            lines.append(line)
        elif line[:1].isspace() and lines and line.strip():
            lines[-1] += " " + line.strip()
    return lines


def _unknown_flags(line: str, options: set[str]) -> list[str]:
    """The flags of the usage line ``growshell [COMMAND] ...`` that its command does not have."""
    words = line.split()
    command = words[1] if len(words) > 1 and words[1] in SUBCOMMANDS else None
    flags = re.findall(r"(?<![\w-])(--?[a-z][\w-]*)", line)
    return [f for f in flags if (f"{command} {f}" if command else f) not in options]


def test_usage_lines_and_flags_exist_in_the_parser():
    """Usage blocks (``text``) and inline ``growshell ...`` spans on every page; every inline
    ```--flag``` of the README, the guides, outputs.md and method.md (benchmarks.md also names
    the benchmark scripts' own flags)."""
    options = _options(build_parser())
    assert all(f"{name} --out" in options for name in SUBCOMMANDS if name != "examples")
    for page, text in PAGES.items():
        usage = [line for block in _blocks("text", text) for line in _usage_lines(block)]
        inline = re.findall(r"`(growshell [^`]*)`", text)
        for line in usage + inline:
            assert not _unknown_flags(line, options), f"{page}: {line!r}: {_unknown_flags(line, options)} not in the parser"
        if page == "README.md" or page.startswith("docs/guide/") or page in ("docs/outputs.md", "docs/method.md"):
            for flag in re.findall(r"`(--[a-z][\w-]*)", text):
                assert any(o.split()[-1] == flag for o in options), f"{page}: {flag}"
    readme_usage = " ".join(_usage_lines(_blocks("text")[0]))
    assert all(f"growshell {name}" in readme_usage for name in SUBCOMMANDS), "a command missing from the README"


@pytest.mark.parametrize("page", [p for p in PAGES if _blocks("bash", PAGES[p])])
def test_bash_blocks_parse_in_the_command_line_parser(page, capsys):
    commands = [argv for block in _blocks("bash", PAGES[page]) for argv in _growshell_commands(block)]
    assert commands, f"{page}: a bash block without a growshell command"
    for argv in commands:
        try:
            args = build_parser().parse_args(argv)
        except SystemExit:
            pytest.fail(f"{page}: growshell {shlex.join(argv)}: {capsys.readouterr().err.strip()}")
        assert args.command == argv[0]


def test_python_blocks_parse():
    blocks = _doc_blocks("python")
    assert any(page == "README.md" for page, _ in blocks)
    for page, body in blocks:
        try:
            ast.parse(body)
        except SyntaxError as error:
            pytest.fail(f"{page}: python block: {error}")


def test_readme_case_file_is_the_bundled_sweet_melon_without_its_history():
    (text,) = _blocks("toml")
    case, bundled = parse_case(text, "README.md"), growshell.load_example("sweet-melon")
    for field in ("name", "domain", "reference", "target", "thickness"):
        assert getattr(case, field) == getattr(bundled, field), field
    assert case.growth_path is None and bundled.growth_path is not None


def test_toml_blocks_are_valid_case_files_or_tables_of_one():
    """A whole case file (``name = ...``) is read as one; a table on its own is read appended to
    the README's case file, so its keys and values are checked too. A mesh case names mesh files
    that are not there: TOML only."""
    (readme_case,) = _blocks("toml")
    for page, body in _doc_blocks("toml"):
        where = f"{page}: toml block {body.splitlines()[0]!r}"
        try:
            doc = tomllib.loads(body)
        except tomllib.TOMLDecodeError as error:
            pytest.fail(f"{where}: {error}")
        if "mesh" in doc.get("target", {}):
            continue
        text = body if "name" in doc else readme_case + "\n" + body
        parse_case(text, where)  # raises CaseFileError / ExpressionError naming the field


# ------------------------------------------------------------------------------------------ links
def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _anchors(text: str) -> set[str]:
    without_code = FENCE.sub("", text)
    return {_slug(h) for h in re.findall(r"^#{1,6} (.*)$", without_code, flags=re.M)}


def test_relative_links_resolve():
    """Every relative link of every page names a file or folder of the repository, and its
    ``#anchor`` a heading there. Links into docs/schema/ may wait for the folder to exist (its
    JSON schemas are written separately); once it does, they resolve like the others."""
    for page, text in PAGES.items():
        for target in re.findall(r"\]\(([^)\s]+)\)", FENCE.sub("", text)):
            if re.match(r"[a-z]+:", target):
                continue  # http(s), mailto
            path, _, anchor = target.partition("#")
            resolved = (ROOT / page).parent / path if path else ROOT / page
            if not resolved.exists() and resolved.resolve().is_relative_to(ROOT / "docs" / "schema") \
                    and not (ROOT / "docs" / "schema").exists():
                continue
            assert resolved.exists(), f"{page}: link {target!r}: no {resolved.relative_to(ROOT)}"
            if anchor and resolved.suffix == ".md":
                assert anchor in _anchors(resolved.read_text()), f"{page}: link {target!r}: no such heading"


def test_the_moved_pages_are_linked_from_the_readme():
    for page in ("docs/method.md", "docs/outputs.md", "docs/benchmarks.md", "docs/guide/commands.md",
                 "docs/guide/case-file.md", "docs/guide/histories.md", "docs/guide/thick-shells.md",
                 "docs/guide/supports-and-loads.md", "docs/guide/compensate.md", "docs/guide/meshes.md",
                 "docs/guide/python-api.md"):
        assert f"]({page})" in README, page
    assert len(README.encode()) <= 10 * 1024


# ----------------------------------------------------------------------------- messages, version
def test_readme_error_example_is_what_the_command_prints(tmp_path, monkeypatch, capsys):
    (example,) = re.findall(r"`(growshell: error: cup\.toml: .*?)`", README, flags=re.S)
    melon = (ROOT / "src" / "growshell" / "examples" / "sweet-melon.toml").read_text()
    (tmp_path / "cup.toml").write_text(melon.replace("thickness = 0.02", "thickness = -0.02"))
    monkeypatch.chdir(tmp_path)
    assert main(["design", "cup.toml", "--out", "runs/cup"]) == 2
    assert capsys.readouterr().err.strip() == " ".join(example.split())
    assert [p.name for p in tmp_path.iterdir()] == ["cup.toml"]


def test_version_prints_the_package_version(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"growshell {growshell.__version__}"


# ------------------------------------------------------------------------- the Python API snippet
def _snippet_statements() -> list[str]:
    (snippet,) = _blocks("python")
    tree = ast.parse(snippet)
    return [ast.get_source_segment(snippet, node) for node in tree.body]


def _missing_piece(statement: str) -> str | None:
    """What the statement needs that this installation lacks, or None."""
    if "simulate(" in statement and not HAVE_NGSOLVE:
        return "gs.simulate needs NGSolve (growshell[fem])"
    return None


def _run_snippet(statements: list[str]) -> tuple[dict, str | None]:
    """Run the statements in order up to the first one this installation cannot run.

    Returns the namespace (``_stdout``: what it printed) and why it stopped (None: it ran all).
    """
    namespace: dict = {}
    stopped = None
    with contextlib.redirect_stdout(io.StringIO()) as out:
        for statement in statements:
            missing = _missing_piece(statement)
            if missing:
                stopped = f"README snippet stops at {statement.split('#')[0].strip()!r}: {missing}"
                break
            exec(compile(statement, "README.md", "exec"), namespace)  # noqa: S102 - the README's own code
    namespace["_stdout"] = out.getvalue()
    return namespace, stopped


#: run after the snippet's design part, in the same fresh interpreter: what it made, and whether
#: anything imported NGSolve (the README: the fem extra is "imported only by simulate")
_DESIGN_PART_REPORT = """
import json as _json, sys as _sys
from pathlib import Path as _Path
print(_json.dumps({
    "G0": list(design.G0.shape), "name": design.case.name, "lambda1_0": float(design.fields["lambda1_0"][0, 0]),
    "read_back": bool((same.G0 == design.G0).all() and (same.G1 == design.G1).all()),
    "npz": _Path("runs/melon-design/growth.npz").is_file(), "ngsolve": "ngsolve" in _sys.modules}))
"""


def test_readme_snippet_designs_without_importing_ngsolve(tmp_path):
    """The snippet up to ``gs.simulate`` in a fresh interpreter: the design of the sweet melon,
    its round trip through its files, and no NGSolve imported on the way."""
    statements = _snippet_statements()
    first_simulation = next(k for k, s in enumerate(statements) if "simulate(" in s)
    code = "\n".join(statements[:first_simulation]) + "\n" + _DESIGN_PART_REPORT
    run = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    made = json.loads(run.stdout.strip().splitlines()[-1])
    assert made["G0"] == [41, 41, 3, 3] and made["name"] == "sweet-melon"
    # Eq:ExampleSphere: lambda1_0 = 8 cos(9 pi/40 (theta2 - 2)), at theta = (0, 0)
    assert made["lambda1_0"] == pytest.approx(8 * math.cos(9 * math.pi / 40 * -2), rel=1e-14)
    assert made["read_back"] and made["npz"]
    assert made["ngsolve"] is False, "the design part of the snippet imported NGSolve"


@pytest.mark.slow
def test_readme_snippet_runs_whole(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    ns, stopped = _run_snippet(_snippet_statements())
    if stopped:
        pytest.skip(stopped)
    sim = ns["sim"]
    # 10 x 5 x 1 Q4 (docs/benchmarks.md, mesh refinement: RMS 8.75e-5 at this mesh)
    assert sim.passed is True and sim.shape_error.rms < 2e-4
    assert ns["_stdout"].split()[0] == "True"
    assert (tmp_path / "runs" / "melon-fem" / "simulation.json").is_file()
