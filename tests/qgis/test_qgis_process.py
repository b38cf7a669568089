"""qgis_process (the command-line Processing runner) loads the enabled plugin
from the profile and lists its provider and algorithms."""

import json

from plugin_harness import PLUGIN_NAME, PROVIDER_ID, make_profile


def _plugin_lines(output):
    """{plugin name: loaded-with-a-provider flag} from `qgis_process plugins`."""
    lines = {}
    for line in output.splitlines():
        if line.startswith(("* ", "  ")) and line[2:].strip():
            lines[line[2:].strip()] = line.startswith("*")
    return lines


def test_enabled_plugin_is_loaded(qgis_process):
    result = qgis_process("plugins")
    assert _plugin_lines(result.stdout).get(PLUGIN_NAME) is True, result.stdout + result.stderr


def test_list_shows_the_provider_and_its_algorithms(qgis_process, provider):
    listed = json.loads(qgis_process("--json", "list").stdout)["providers"]
    assert PROVIDER_ID in listed, sorted(listed)
    assert listed[PROVIDER_ID]["name"] == "profileshift"
    assert listed[PROVIDER_ID]["is_active"]
    expected = sorted(alg.id() for alg in provider.algorithms())
    assert sorted(listed[PROVIDER_ID].get("algorithms", {})) == expected

    text = qgis_process("list").stdout
    assert "profileshift" in text.splitlines()
    for algorithm_id in expected:
        assert algorithm_id in text


def test_plugins_enable(qgis_process, plugin_zip, tmp_path):
    profile = make_profile(tmp_path / "config", plugin_zip, enabled=False)
    before = qgis_process("plugins", config_dir=profile.config_dir)
    assert _plugin_lines(before.stdout).get(PLUGIN_NAME) is False, before.stdout
    assert PROVIDER_ID not in json.loads(qgis_process("--json", "list", config_dir=profile.config_dir).stdout)["providers"]

    qgis_process("plugins", "enable", PLUGIN_NAME, config_dir=profile.config_dir)

    after = qgis_process("plugins", config_dir=profile.config_dir)
    assert _plugin_lines(after.stdout).get(PLUGIN_NAME) is True, after.stdout + after.stderr
    assert PROVIDER_ID in json.loads(qgis_process("--json", "list", config_dir=profile.config_dir).stdout)["providers"]
