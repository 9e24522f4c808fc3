"""`taskstream serve`: every setting a flag with its environment variable, and a bad
value one line, before anything is served."""

from __future__ import annotations

import dataclasses

from taskstream.service.settings import ServiceSettings
from tests.test_cli import run_main


def test_help_names_each_setting_and_its_variable(capsys):
    code, out, _ = run_main(["serve", "--help"], capsys)
    assert code == 0
    text = " ".join(out.split())
    for f in dataclasses.fields(ServiceSettings):
        assert "--" + f.name.replace("_", "-") in text
        assert "$" + f.metadata["env"] in text


def test_a_bad_setting_is_one_line(capsys, monkeypatch):
    code, _, err = run_main(["serve", "--port", "0"], capsys)
    assert code == 2
    assert err.strip() == "taskstream serve: error: port: got 0; allowed: an integer >= 1"
    monkeypatch.setenv("TASKSTREAM_MAX_SESSIONS", "many")
    code, _, err = run_main(["serve"], capsys)
    assert code == 2
    assert "TASKSTREAM_MAX_SESSIONS: got 'many'; allowed: an integer" in err


def test_the_environment_gives_the_settings_and_flags_win():
    settings = ServiceSettings.from_env({"TASKSTREAM_PORT": "9001", "TASKSTREAM_TOKEN": "t"})
    assert (settings.port, settings.token) == (9001, "t")
    assert ServiceSettings.from_env({"TASKSTREAM_PORT": "9001"}, port=9002).port == 9002
    assert ServiceSettings.from_env(settings.to_env()) == settings
