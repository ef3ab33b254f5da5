"""A component class named in a config: a key of a registry, or ``module:Class``.

Stages (``kind``) and moves (``correction``) are chosen this way, so that a new one is its own
file named in its config, with no edit of the registry.
"""

from __future__ import annotations

import importlib

from ..errors import ConfigError


def named_class(name, registry: dict, base: type, what: str, check=None) -> type:
    """The class ``name`` names: ``registry[name]`` or the ``module:Class`` it spells, which must
    subclass ``base`` (and pass ``check(cls)`` if given). ``what`` (e.g. ``stage.kind``) prefixes
    every error, which lists the registry's names."""
    if isinstance(name, str) and ":" in name:
        module, _, attr = name.partition(":")
        try:
            cls = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as err:
            raise ConfigError(f"{what}={name!r}: cannot import it ({err})") from err
        if not (isinstance(cls, type) and issubclass(cls, base)
                and (check is None or check(cls))):
            raise ConfigError(f"{what}={name!r} is not a {base.__name__} class"
                              + (" with Options" if check is not None else ""))
        return cls
    if name not in registry:
        raise ConfigError(f"{what}={name!r} is not one of {', '.join(registry)} "
                          "(or module:Class)")
    return registry[name]
