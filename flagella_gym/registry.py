"""A name → object registry for the package's pluggable parts (models, env rungs): each entry
must implement the registry's protocol, and a wrong name is a ValueError naming the valid ones.
"""

from __future__ import annotations

from typing import Generic, TypeVar

__all__ = ["Registry"]

T = TypeVar("T")


class Registry(Generic[T]):
    """Entries by their ``name`` attribute, in registration order.

    Args:
        what: the parameter that names an entry, for error messages (e.g. "model").
        protocol: a runtime-checkable protocol every entry implements.
    """

    def __init__(self, what: str, protocol: type):
        self.what, self.protocol = what, protocol
        self._entries: dict[str, T] = {}

    def register(self, entry: T) -> T:
        """Add (or replace) ``entry`` under its name; returns it."""
        if not isinstance(entry, self.protocol):
            raise TypeError(f"{entry!r} does not implement {self.protocol.__module__}."
                            f"{self.protocol.__qualname__}")
        self._entries[entry.name] = entry
        return entry

    def unregister(self, name: str) -> None:
        """Remove the entry ``name``."""
        self.get(name)
        del self._entries[name]

    def names(self) -> tuple[str, ...]:
        return tuple(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def get(self, name: str) -> T:
        """The entry ``name`` (ValueError naming the registered ones)."""
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            raise ValueError(f"{self.what} must be one of {self.names()}, got {name!r}") from None
