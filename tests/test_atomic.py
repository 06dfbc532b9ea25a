"""Output directories never destroy a user's data (growshell.io.atomic and the CLI's --out)."""

from __future__ import annotations

import json

import pytest

from growshell.api import bundled_examples
from growshell.cli.main import main
from growshell.errors import GrowshellError
from growshell.io import MARKER, OutputExistsError, atomic_output_dir, check_output_dir, write_new_file

MELON = bundled_examples()["sweet-melon"]


# --------------------------------------------------------------------------- the context manager
def test_creates_final_and_parents_with_a_marker(tmp_path):
    final = tmp_path / "a" / "b" / "out"
    with atomic_output_dir(final, command="design") as tmp:
        assert tmp.parent == final.parent and tmp.name.startswith(".out.tmp-")
        assert not final.exists()
        (tmp / "x.txt").write_text("new")
        (tmp / "sub").mkdir()
        (tmp / "sub" / "y.csv").write_text("1")
    assert (final / "x.txt").read_text() == "new"
    marker = json.loads((final / MARKER).read_text())
    assert marker["command"] == "design" and marker["files"] == ["sub/y.csv", "x.txt"]
    assert sorted(p.name for p in final.parent.iterdir()) == ["out"]


def test_replaces_its_own_earlier_output(tmp_path):
    final = tmp_path / "out"
    with atomic_output_dir(final, command="design") as tmp:
        (tmp / "old.txt").write_text("old")
    with atomic_output_dir(final, command="design") as tmp:
        (tmp / "new.txt").write_text("new")
    assert sorted(p.name for p in final.iterdir()) == [MARKER, "new.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_replaces_an_empty_directory(tmp_path):
    final = tmp_path / "out"
    final.mkdir()
    with atomic_output_dir(final, command="design") as tmp:
        (tmp / "new.txt").write_text("new")
    assert (final / "new.txt").read_text() == "new"


@pytest.mark.parametrize("intruder", ["notes.txt", "sub/notes.txt"])
def test_refuses_an_own_output_holding_a_users_file(tmp_path, intruder):
    final = tmp_path / "out"
    with atomic_output_dir(final, command="design") as tmp:
        (tmp / "sub").mkdir()
        (tmp / "sub" / "a.csv").write_text("a")
    (final / intruder).write_text("mine")
    with pytest.raises(OutputExistsError, match="not an earlier output"):
        with atomic_output_dir(final, command="design"):
            pytest.fail("body must not run")
    assert (final / intruder).read_text() == "mine"


def test_refuses_another_commands_output(tmp_path):
    final = tmp_path / "out"
    with atomic_output_dir(final, command="simulate") as tmp:
        (tmp / "a.txt").write_text("a")
    with pytest.raises(OutputExistsError, match="growshell design"):
        check_output_dir(final, command="design")


def test_refuses_a_foreign_directory_unless_forced(tmp_path):
    final = tmp_path / "existing"
    final.mkdir()
    (final / "notes.txt").write_text("mine")
    with pytest.raises(OutputExistsError) as info:
        with atomic_output_dir(final, command="design"):
            pytest.fail("body must not run")
    assert isinstance(info.value, GrowshellError) and "--force" in str(info.value)
    assert (final / "notes.txt").read_text() == "mine"
    with atomic_output_dir(final, command="design", force=True) as tmp:
        (tmp / "new.txt").write_text("new")
    assert sorted(p.name for p in final.iterdir()) == [MARKER, "new.txt"]


def test_a_forged_marker_does_not_hide_user_files(tmp_path):
    final = tmp_path / "out"
    final.mkdir()
    (final / MARKER).write_text("not json")
    (final / "thesis.tex").write_text("mine")
    with pytest.raises(OutputExistsError):
        check_output_dir(final, command="design")


@pytest.mark.parametrize("exc", [RuntimeError, KeyboardInterrupt])
def test_exception_leaves_nothing(tmp_path, exc):
    final = tmp_path / "out"
    with pytest.raises(exc):
        with atomic_output_dir(final, command="design") as tmp:
            (tmp / "partial.txt").write_text("partial")
            raise exc()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("exc", [ValueError, KeyboardInterrupt])
def test_exception_keeps_the_old_output(tmp_path, exc):
    final = tmp_path / "out"
    with atomic_output_dir(final, command="design") as tmp:
        (tmp / "old.txt").write_text("old")
    with pytest.raises(exc):
        with atomic_output_dir(final, command="design") as tmp:
            (tmp / "old.txt").write_text("half-new")
            raise exc()
    assert (final / "old.txt").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_never_replaces_a_file_or_a_link(tmp_path):
    final = tmp_path / "out"
    final.write_text("a file")
    with pytest.raises(OutputExistsError, match="not a directory"):
        check_output_dir(final, command="design", force=True)
    (tmp_path / "real").mkdir()
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "real")
    with pytest.raises(OutputExistsError, match="not a directory"):
        check_output_dir(link, command="design", force=True)
    assert final.read_text() == "a file"


@pytest.mark.parametrize("name", [".", "..", ""])
def test_needs_a_name_of_its_own(name):
    with pytest.raises(OutputExistsError, match="name of its own"):
        check_output_dir(name, command="design", force=True)


def test_never_replaces_the_cwd_a_parent_of_it_or_a_case_holder_even_forced(tmp_path, monkeypatch):
    work = tmp_path / "project" / "work"
    work.mkdir(parents=True)
    case = tmp_path / "cases" / "deep" / "cup.toml"
    case.parent.mkdir(parents=True)
    case.write_text(MELON)
    monkeypatch.chdir(work)
    for final in (work, work.parent, tmp_path):
        with pytest.raises(OutputExistsError, match="current directory"):
            check_output_dir(final, command="design", force=True)
    for final in (case.parent, case.parent.parent):
        with pytest.raises(OutputExistsError, match="cup.toml"):
            check_output_dir(final, command="design", force=True, protect=[case])
    check_output_dir(work / "runs", command="design", force=True, protect=[case])


def test_write_new_file(tmp_path):
    path = tmp_path / "a" / "x.toml"
    write_new_file(path, "one")
    write_new_file(path, "one")  # the same text: nothing to refuse
    with pytest.raises(OutputExistsError, match="--force"):
        write_new_file(path, "two")
    assert path.read_text() == "one"
    write_new_file(path, "two", force=True)
    assert path.read_text() == "two"
    assert sorted(p.name for p in path.parent.iterdir()) == ["x.toml"]


# --------------------------------------------------------------------------- the command line
def _design(*args):
    return main(["-q", "design", *map(str, args), "--grid", "9", "9", "--no-figures"])


def test_cli_out_cwd_keeps_the_users_files(tmp_path, monkeypatch, capsys):
    """`growshell design cup.toml --out "$PWD"` once deleted thesis.tex and the case file."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "cup.toml").write_text(MELON)
    (tmp_path / "thesis.tex").write_text("mine")
    for out in (tmp_path, ".", tmp_path / ".."):
        assert _design("cup.toml", "--out", out) == 2
        assert _design("cup.toml", "--out", out, "--force") == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 2 and all(line.startswith("growshell: error: ") for line in err)
        assert "Traceback" not in "".join(err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cup.toml", "thesis.tex"]
    assert (tmp_path / "thesis.tex").read_text() == "mine"


def test_cli_existing_directory_is_refused_then_forced(tmp_path, capsys):
    case = tmp_path / "cup.toml"
    case.write_text(MELON)
    out = tmp_path / "myruns" / "existing"
    out.mkdir(parents=True)
    (out / "notes.txt").write_text("mine")
    assert _design(case, "--out", out) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{out}: exists and is not an earlier output" in err
    assert (out / "notes.txt").read_text() == "mine"
    assert _design(case, "--out", out, "--force") == 0
    assert not (out / "notes.txt").exists() and (out / "summary.json").is_file()
    assert _design(case, "--out", out) == 0  # its own output: replaced without --force


def test_cli_never_replaces_the_directory_of_the_case_file(tmp_path, capsys):
    cases = tmp_path / "cases"
    cases.mkdir()
    (cases / "cup.toml").write_text(MELON)
    assert _design(cases / "cup.toml", "--out", cases, "--force") == 2
    assert "cup.toml; growshell never replaces it" in capsys.readouterr().err
    assert (cases / "cup.toml").read_text() == MELON


def test_cli_examples_refuse_to_overwrite_a_users_edit(tmp_path, capsys):
    out = tmp_path / "cases"
    assert main(["examples", "sweet-melon", "--out", str(out)]) == 0
    assert main(["examples", "sweet-melon", "--out", str(out)]) == 0  # unchanged: fine
    (out / "sweet-melon.toml").write_text("# my edit\n")
    capsys.readouterr()
    assert main(["examples", "sweet-melon", "apple", "--out", str(out)]) == 2
    assert "sweet-melon.toml exists and differs" in capsys.readouterr().err
    assert (out / "sweet-melon.toml").read_text() == "# my edit\n"
    assert not (out / "apple.toml").exists()  # all or nothing
    assert main(["examples", "sweet-melon", "--out", str(out), "--force"]) == 0
    assert (out / "sweet-melon.toml").read_text() != "# my edit\n"
