"""Build hook: ship the repository's Hydra config tree ``conf/`` in the wheel as ``testbed/conf``.

An installed ``hybridslam-run`` looks for its configs there (``testbed.app.config.conf_dir``);
a checkout or an editable install reads ``conf/`` in place. Everything else is in pyproject.toml.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

CONF = Path(__file__).resolve().parent / "conf"


def _not_yaml(folder, names):
    return [n for n in names if not (n.endswith(".yaml") or (Path(folder) / n).is_dir())]


class BuildPyWithConf(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        if not (CONF / "config.yaml").is_file():
            raise SystemExit(f"setup.py: the Hydra config tree {CONF} is missing")
        shutil.copytree(CONF, Path(self.build_lib) / "testbed" / "conf", ignore=_not_yaml,
                        dirs_exist_ok=True)


setup(cmdclass={"build_py": BuildPyWithConf})
