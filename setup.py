"""Build hook: a wheel carries the checkout's ``configs/`` and ``checkpoints/`` (the shipped
configs, the zoo manifest and its small models) as package data under ``fcbv/_data/``, where
:func:`fcbv.config.resource` finds them once fcbv is installed without its checkout. Everything
else is in pyproject.toml."""

from __future__ import annotations

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

#: The checkout's folders a wheel ships (fcbv.config.PACKAGE_DATA inside the package).
SHIPPED_FOLDERS = ("configs", "checkpoints")


class BuildPyWithData(build_py):
    """``build_py`` that also copies :data:`SHIPPED_FOLDERS` into ``fcbv/_data/``."""

    def run(self) -> None:
        super().run()
        root = Path(__file__).resolve().parent
        for folder in SHIPPED_FOLDERS:
            source, target = root / folder, Path(self.build_lib) / "fcbv" / "_data" / folder
            if not source.is_dir():
                raise FileNotFoundError(f"{source}: a wheel ships it as package data; build from a full checkout or sdist")
            if target.exists():
                shutil.rmtree(target)
            shutil.copytree(source, target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))


setup(cmdclass={"build_py": BuildPyWithData})
