"""A sweep spec's name and bytes: refused in one line naming the file and the key."""

import pytest

from pneumo_fmu.cli import main
from pneumo_fmu.studies.sweep_spec import load_spec, parse_spec


@pytest.mark.parametrize("name", ["../../somewhere", "a/b", "a\\b", "a\x00b", "..", "x..y"])
def test_a_name_that_is_not_a_plain_folder_name_is_refused(name):
    with pytest.raises(ValueError, match="names the results folder results/sweep-<name>"):
        parse_spec({"sweep": {"name": name}, "fixed": {"law": "twisting"}})


@pytest.mark.parametrize("name", ["robustness", "bench-uncertainty_2", "v1.2"])
def test_a_plain_name_is_taken(name):
    assert parse_spec({"sweep": {"name": name}, "fixed": {"law": "twisting"}}).name == name


def test_a_name_with_nul_is_one_line_from_the_command(tmp_path, capsys):
    spec = tmp_path / "nul.toml"
    spec.write_text('[sweep]\nname = "a\\u0000b"\n[fixed]\nlaw = "twisting"\n')
    assert main(["sweep", str(spec)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"pneumo-fmu: error: {spec}: [sweep] 'name'")
    assert "\x00" not in err  # the NUL is written escaped
    assert not (tmp_path / "results").exists()


def test_a_spec_that_is_not_utf8_is_refused_naming_the_file(tmp_path):
    spec = tmp_path / "latin1.toml"
    spec.write_bytes('[sweep]\nname = "caf\u00e9"\n'.encode("latin-1"))
    with pytest.raises(ValueError, match=f"{spec}: not UTF-8 text \\(byte 0xe9 at offset 19\\)"):
        load_spec(spec)
