"""Output directories never destroy a user's data (growshell.io.atomic and the CLI's --out)."""

from __future__ import annotations

import json

import pytest

from growshell.api import bundled_examples
from growshell.cli.main import main
from growshell.errors import GrowshellError
from growshell.io import MARKER, OutputExistsError, atomic_output_dir, check_output_dir, write_new_file
from growshell.io.atomic import FILES_MARKER
from growshell.references import WIDER_CYLINDER_CASE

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
@pytest.mark.parametrize("force", [False, True])
def test_never_replaces_an_own_output_holding_a_users_file(tmp_path, intruder, force):
    final = tmp_path / "out"
    with atomic_output_dir(final, command="design") as tmp:
        (tmp / "sub").mkdir()
        (tmp / "sub" / "a.csv").write_text("a")
    (final / intruder).write_text("mine")
    with pytest.raises(OutputExistsError, match=f"holds {intruder}, which growshell did not write"):
        with atomic_output_dir(final, command="design", force=force):
            pytest.fail("body must not run")
    assert (final / intruder).read_text() == "mine"


def test_another_commands_output_is_replaced_only_with_force(tmp_path):
    final = tmp_path / "out"
    with atomic_output_dir(final, command="simulate") as tmp:
        (tmp / "a.txt").write_text("a")
    with pytest.raises(OutputExistsError, match="output of 'growshell simulate', not of 'growshell design'") as info:
        check_output_dir(final, command="design")
    assert str(info.value).endswith("pass force=True to replace it")
    assert info.value.command_line_message().endswith("use --force to replace it")
    with atomic_output_dir(final, command="design", force=True) as tmp:
        (tmp / "b.txt").write_text("b")
    assert sorted(p.name for p in final.iterdir()) == [MARKER, "b.txt"]


@pytest.mark.parametrize("force", [False, True])
def test_never_replaces_a_foreign_directory(tmp_path, force):
    """`design base.toml --out mine --force` once deleted mine/notes.txt."""
    final = tmp_path / "existing"
    final.mkdir()
    (final / "notes.txt").write_text("mine")
    with pytest.raises(OutputExistsError, match="holds notes.txt, which growshell did not write") as info:
        with atomic_output_dir(final, command="design", force=force):
            pytest.fail("body must not run")
    assert isinstance(info.value, GrowshellError) and not info.value.forceable
    assert (final / "notes.txt").read_text() == "mine"


def test_never_replaces_a_directory_holding_another_output(tmp_path):
    """`design base.toml --out runs --force` once wiped the earlier design runs/strthick."""
    runs = tmp_path / "runs"
    with atomic_output_dir(runs / "strthick", command="design") as tmp:
        (tmp / "summary.json").write_text("{}")
    with pytest.raises(OutputExistsError, match="holds strthick/, which growshell did not write"):
        check_output_dir(runs, command="design", force=True)
    (runs / "strthick" / "empty").mkdir()  # an empty directory of the user's, inside an output
    with pytest.raises(OutputExistsError, match="holds empty/, which"):
        check_output_dir(runs / "strthick", command="design", force=True)
    assert (runs / "strthick" / "summary.json").read_text() == "{}"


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
    with pytest.raises(OutputExistsError, match="growshell wrote an earlier version") as info:
        write_new_file(path, "two")
    assert "force=True" in str(info.value)
    assert path.read_text() == "one"
    write_new_file(path, "two", force=True)  # growshell's own earlier file: replaced with force
    assert path.read_text() == "two"
    assert sorted(p.name for p in path.parent.iterdir()) == [FILES_MARKER, "x.toml"]


@pytest.mark.parametrize("force", [False, True])
def test_write_new_file_never_replaces_a_users_file(tmp_path, force):
    path = tmp_path / "x.toml"
    path.write_text("mine")
    with pytest.raises(OutputExistsError, match="was not written by growshell"):
        write_new_file(path, "two", force=force)
    write_new_file(tmp_path / "y.toml", "one")
    (tmp_path / "y.toml").write_text("edited")  # growshell's file, edited since
    with pytest.raises(OutputExistsError, match="edited since"):
        write_new_file(tmp_path / "y.toml", "two", force=force)
    assert path.read_text() == "mine" and (tmp_path / "y.toml").read_text() == "edited"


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


def test_cli_a_users_directory_is_refused_even_forced(tmp_path, capsys):
    case = tmp_path / "cup.toml"
    case.write_text(WIDER_CYLINDER_CASE)
    out = tmp_path / "myruns" / "existing"
    out.mkdir(parents=True)
    (out / "notes.txt").write_text("mine")
    for flags in ((), ("--force",)):
        assert _design(case, "--out", out, *flags) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"--out {out}: holds notes.txt, which growshell did not write" in err
        assert "--force or force=True" in err
    assert (out / "notes.txt").read_text() == "mine"
    (out / "notes.txt").unlink()
    assert _design(case, "--out", out) == 0  # an empty directory
    assert _design(case, "--out", out) == 0  # its own output: replaced without --force


def test_cli_another_commands_output_needs_force(tmp_path, capsys):
    case = tmp_path / "cup.toml"
    case.write_text(WIDER_CYLINDER_CASE)
    out = tmp_path / "out"
    with atomic_output_dir(out, command="simulate") as tmp:
        (tmp / "simulation.json").write_text("{}")
    assert _design(case, "--out", out) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.strip().endswith("use --force to replace it")
    assert _design(case, "--out", out, "--force") == 0
    assert (out / "summary.json").is_file() and not (out / "simulation.json").exists()


def test_cli_out_equal_to_an_input_reads_plainly(tmp_path, capsys):
    case = tmp_path / "cup.toml"
    case.write_text(WIDER_CYLINDER_CASE)
    design = tmp_path / "runs"
    assert _design(case, "--out", design) == 0
    capsys.readouterr()
    assert main(["-q", "simulate", str(case), "--design", str(design), "--out", str(design)]) == 2
    err = capsys.readouterr().err
    assert f"--out {design}: is an input of this run ({design}); growshell never replaces it" in err


def test_cli_never_replaces_the_directory_of_the_case_file(tmp_path, capsys):
    cases = tmp_path / "cases"
    cases.mkdir()
    (cases / "cup.toml").write_text(MELON)
    assert _design(cases / "cup.toml", "--out", cases, "--force") == 2
    assert "holds an input of this run (" in (err := capsys.readouterr().err) and "cup.toml); growshell never" in err
    assert (cases / "cup.toml").read_text() == MELON


def test_cli_examples_never_overwrite_a_users_edit(tmp_path, capsys):
    out = tmp_path / "cases"
    assert main(["examples", "sweet-melon", "--out", str(out)]) == 0
    assert main(["examples", "sweet-melon", "--out", str(out)]) == 0  # unchanged: fine
    (out / "sweet-melon.toml").write_text("# my edit\n")
    capsys.readouterr()
    for flags in ((), ("--force",)):
        assert main(["examples", "sweet-melon", "apple", "--out", str(out), *flags]) == 2
        assert "sweet-melon.toml exists, differs from the bundled example and was not written by growshell" \
            in capsys.readouterr().err
        assert (out / "sweet-melon.toml").read_text() == "# my edit\n"
        assert not (out / "apple.toml").exists()  # all or nothing


def test_cli_examples_force_replaces_an_earlier_version_growshell_wrote(tmp_path, capsys):
    out = tmp_path / "cases"
    write_new_file(out / "sweet-melon.toml", "# an earlier bundled version\n")
    assert main(["examples", "sweet-melon", "--out", str(out)]) == 2
    assert capsys.readouterr().err.strip().endswith("use --force to replace it")
    assert main(["examples", "sweet-melon", "--out", str(out), "--force"]) == 0
    assert (out / "sweet-melon.toml").read_text() == MELON


def test_cli_examples_list_every_file_written(tmp_path, capsys):
    out = tmp_path / "cases"
    assert main(["examples", "plate-saddle", "--out", str(out)]) == 0
    printed = capsys.readouterr().out.split()
    assert printed[0] == str(out / "plate-saddle.toml") and len(printed) >= 3
    assert sorted(printed) == sorted(str(p) for p in out.iterdir() if p.name != FILES_MARKER)


def test_python_save_says_force_true(tmp_path):
    from growshell import api

    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    case = tmp_path / "cup.toml"
    case.write_text(WIDER_CYLINDER_CASE)
    design = api.design(api.load_case(case), grid=(9, 9))
    with pytest.raises(OutputExistsError, match="holds notes.txt") as info:
        api.save_design(design, out, figures=False, force=True)
    assert "--force or force=True" in str(info.value)
    with atomic_output_dir(tmp_path / "sim", command="simulate") as tmp:
        (tmp / "a.txt").write_text("a")
    with pytest.raises(OutputExistsError, match="pass force=True to replace it"):
        api.save_design(design, tmp_path / "sim", figures=False)
    api.save_design(design, tmp_path / "sim", figures=False, force=True)
    assert (tmp_path / "sim" / "summary.json").is_file()
