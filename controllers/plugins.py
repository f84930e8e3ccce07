"""One way to find a plug-in, for every kind there is (laws, paths, shapes): pure code.

A `Registry` holds one kind. A plug-in is named in one of three ways:
- a registered name: the project's own, `register(name, cls)` for this process only
  (notebooks, tests), or an installed package's entry point in the kind's group
  (`[project.entry-points."formation_sil.paths"] spiral = "mylab.paths:Spiral"`);
- `package.module:Class`, imported from the Python path (PYTHONPATH or an installed package).
A fleet's nodes are other processes, so what they fly must be importable by name or
`module:Class`; `register` reaches only the process that called it.
"""

from __future__ import annotations

import importlib
from typing import Any


class PluginError(ValueError):
    """A plug-in cannot be found or is not of its kind; the message says which and why."""


class Registry:
    """The single list of one kind of plug-in.

    kind: the word the messages use ("law", "path", "shape"); group: the entry-point group;
    builtin: the project's own, name -> class, in the order listed; error: the exception
    raised (a PluginError or a subclass of ValueError); method: what a class of the kind
    has, as the messages write it ("update(inp)"): a class without it is refused.
    """

    def __init__(self, kind: str, group: str, builtin: dict[str, type], error: type[Exception], method: str):
        self.kind, self.group, self.error, self.method = kind, group, error, method
        self.builtin = dict(builtin)
        self._registered: dict[str, type] = {}

    def register(self, name: str, cls: type) -> None:
        """Make `cls` known as `name` in this process."""
        if not isinstance(name, str) or not name or ":" in name:
            raise ValueError(f"a {self.kind}'s name is a non-empty word without ':', got {name!r}")
        self._registered[name] = self.check(cls, name)

    def unregister(self, name: str) -> None:
        """Forget a name `register` gave (tests, notebooks)."""
        self._registered.pop(name, None)

    def check(self, cls: object, what: str) -> type:
        if not isinstance(cls, type):
            raise self.error(f"{what} is not a {self.kind}: it is a {type(cls).__name__}, not a class")
        if not callable(getattr(cls, self.method.split("(")[0], None)):
            raise self.error(f"{what} is not a {self.kind}: {cls.__name__} has no {self.method} method")
        return cls

    def _entry_points(self) -> dict[str, Any]:
        """Installed packages' plug-ins, name -> EntryPoint (looked up only when asked:
        importlib.metadata is slow to import, and every node imports the registries)."""
        import importlib.metadata

        return {ep.name: ep for ep in importlib.metadata.entry_points(group=self.group)}

    def names(self) -> tuple[str, ...]:
        """Every name: the project's first, then this process's, then installed packages'."""
        out = list(self.builtin) + [n for n in self._registered if n not in self.builtin]
        return tuple(out + sorted(n for n in self._entry_points() if n not in out))

    def is_builtin(self, spec: object) -> bool:
        return isinstance(spec, str) and spec in self.builtin

    def resolve(self, spec: object) -> type:
        """The class a name or `module:Class` stands for; `error` says what is wrong."""
        kind = self.kind
        if not isinstance(spec, str) or not spec.strip():
            raise self.error(f"a {kind} is a name or module:Class, got {spec!r}")
        if spec in self.builtin:
            return self.builtin[spec]
        if spec in self._registered:
            return self._registered[spec]
        if ":" not in spec:
            eps = self._entry_points()
            if spec in eps:
                try:
                    return self.check(eps[spec].load(), f"{spec!r} (entry point {eps[spec].value})")
                except self.error:
                    raise
                except Exception as exc:
                    raise self.error(
                        f"the entry point {spec!r} ({eps[spec].value}) does not load: {type(exc).__name__}: {exc}"
                    ) from None
            raise self.error(f"no {kind} {spec!r}: the {kind}s are {', '.join(self.names())}, or give module:Class")
        module_name, _, attr = spec.partition(":")
        if not module_name or not attr:
            raise self.error(f"a {kind} given as module:Class needs both parts, got {spec!r}")
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name and module_name.startswith(exc.name):
                raise self.error(f"no module {module_name!r} for the {kind} {spec!r} (is it on PYTHONPATH?)") from None
            raise self.error(f"the module {module_name!r} of the {kind} {spec!r} does not import: {exc}") from None
        except Exception as exc:
            raise self.error(
                f"the module {module_name!r} of the {kind} {spec!r} does not import: {type(exc).__name__}: {exc}"
            ) from None
        obj: object = module
        for part in attr.split("."):
            if not hasattr(obj, part):
                raise self.error(f"no class {attr!r} in the module {module_name!r} ({kind} {spec!r})")
            obj = getattr(obj, part)
        return self.check(obj, spec)


def resolve_field(registry: Registry, spec: object, field: str) -> type:
    """registry.resolve(spec) for a scenario's field (`[leader] path`, `shape`): an unknown
    bare name lists the names there are; any other error is prefixed with the field."""
    try:
        return registry.resolve(spec)
    except registry.error as exc:
        if isinstance(spec, str) and ":" not in spec and spec not in registry.names():
            raise registry.error(
                f"{field} must be one of {', '.join(registry.names())}, or module:Class; got {spec!r}"
            ) from None
        raise registry.error(f"{field}: {exc}") from None


def keywords(cls: type, skip: int = 0) -> tuple[set[str], set[str], bool]:
    """(every keyword, the required ones, takes **kwargs) of cls's constructor, after its
    first `skip` positional parameters (self excluded)."""
    import inspect

    params = list(inspect.signature(cls).parameters.values())[skip:]
    named = [p for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
    return (
        {p.name for p in named},
        {p.name for p in named if p.default is p.empty},
        any(p.kind is p.VAR_KEYWORD for p in params),
    )
