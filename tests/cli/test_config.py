"""``smarthand config show``: the default scenario, as TOML that reads back as the default."""

import tomllib

from smarthand.cli.main import main
from smarthand.models import default_scenario_text


def test_config_show_is_the_default(capsys):
    assert main(["config", "show"]) == 0
    assert tomllib.loads(capsys.readouterr().out) == tomllib.loads(default_scenario_text())
