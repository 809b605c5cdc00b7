"""One registry for each family of interchangeable methods (inverse kinematics, controllers).

A foundation module: it imports no stage of the package.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

from smarthand._validation import SmarthandError

__all__ = ["Registry"]

T = TypeVar("T")


class Registry(dict[str, T]):
    """A name -> entry mapping whose lookup error lists the registered names.

    Parameters
    ----------
    parameter : str
        The user-facing name of the choice, used in errors: ``"`method` must be one of [...], got 'x'"``.

    Examples
    --------
    >>> METHODS = Registry("method")
    >>> @METHODS.register("double")
    ... def double(x):
    ...     return 2 * x
    >>> METHODS.lookup("double")(3)
    6
    """

    def __init__(self, parameter: str):
        super().__init__()
        self.parameter = parameter

    def register(self, name: str) -> Callable[[T], T]:
        """Decorator adding its argument to the registry under `name` (a later registration replaces it).

        Parameters
        ----------
        name : str
            The key users select the entry by.
        """

        def deco(entry: T) -> T:
            self[name] = entry
            return entry

        return deco

    def lookup(self, name: str) -> T:
        """The entry registered as `name`.

        Parameters
        ----------
        name : str
            A registered key.

        Raises
        ------
        SmarthandError
            If `name` is not registered, listing the names that are.
        """
        if name not in self:
            raise SmarthandError(f"`{self.parameter}` must be one of {sorted(self)}, got {name!r}")
        return self[name]
