"""What the database can hold, as types for the API's inputs: a value past these limits is answered 422 with
the limit named, not sent to the database to fail there as a 500.

- ``RowId``: the id of a row (in a path, a query or a body). Primary and foreign keys are INTEGER columns:
  32-bit on PostgreSQL (SQLite's are 64-bit), so an id is 1 … 2 147 483 647.
- ``Offset``: how many rows a page skips; OFFSET takes a 64-bit integer on both databases.
- ``Text`` (or ``NulFree`` added to a string type): text without the NUL character, which PostgreSQL cannot
  store or compare (SQLite can). Every string that reaches a text column or a filter on one is ``Text``.
"""

from __future__ import annotations

from typing import Annotated, Final

from annotated_types import Ge, Le
from pydantic import AfterValidator

INT32_MAX: Final = 2**31 - 1
INT64_MAX: Final = 2**63 - 1

RowId = Annotated[int, Ge(1), Le(INT32_MAX)]
Offset = Annotated[int, Ge(0), Le(INT64_MAX)]

NUL_REFUSED: Final = "must not contain the NUL character (\\u0000)"


def _refuse_nul(value: str) -> str:
    if "\x00" in value:
        raise ValueError(NUL_REFUSED)
    return value


NulFree = AfterValidator(_refuse_nul)
Text = Annotated[str, NulFree]
