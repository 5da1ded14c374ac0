"""The number types of spec fields: finite, and never coerced from a string or a boolean.

`Number` accepts an int or a float (YAML's `2` and `2.0`) and refuses `.nan`, `.inf`, `"2"` and
`true`, which pydantic's lax float would turn into 2.0 or 1.0, so a typo fails in `bsn validate`
with its line instead of training on a value nobody wrote.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import AllowInfNan, Strict

Number = Annotated[float, Strict(), AllowInfNan(False)]
