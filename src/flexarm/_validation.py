"""Shared base model: frozen, no unknown fields, finite numbers, readable errors."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError

from .errors import ParameterError

# Extra advice appended to an error on a given field name.
_HINTS = {
    "contact_ratio": "the contact point λl must lie on the link: 0 < λ ≤ 1",
    "damping": "the contact point is massless, so the surface needs damping v_e > 0",
}


def format_validation_error(exc: ValidationError, root: str) -> str:
    """One line per problem: ``root.path = value: message``."""
    lines = []
    for err in exc.errors():
        path = ".".join(str(p) for p in (root, *err["loc"]) if p != "")
        kind = err["type"]
        if kind == "extra_forbidden":
            lines.append(f"{path}: unknown field (value {err.get('input')!r}), check the spelling")
            continue
        if kind == "missing":
            lines.append(f"{path}: required field is missing")
            continue
        inner = (err.get("ctx") or {}).get("error")
        if kind == "value_error" and isinstance(inner, ParameterError):
            # a nested parameter object already explained itself: re-root its paths
            for part in str(inner).split("; "):
                head, _, rest = part.partition(".")
                lines.append(f"{path}.{rest}" if rest else f"{path}: {part}")
            continue
        msg = err["msg"].removeprefix("Value error, ")
        if not err["loc"] and kind == "value_error":
            lines.append(f"{path}: {msg}")
            continue
        if kind in ("finite_number",):
            msg = "must be a finite number (NaN and inf are not allowed)"
        line = f"{path} = {err.get('input')!r}: {msg}"
        hint = _HINTS.get(str(err["loc"][-1])) if err["loc"] else None
        if hint and kind not in ("float_type", "int_type", "bool_type"):
            line += f" ({hint})"
        lines.append(line)
    return "; ".join(lines)


class Frozen(BaseModel):
    """Base of every parameter object: immutable, strict, finite, no unknown fields."""

    model_config = ConfigDict(
        frozen=True, extra="forbid", allow_inf_nan=False, strict=True, validate_default=True
    )

    def __init__(self, **data: Any):
        try:
            super().__init__(**data)
        except ValidationError as exc:
            raise ParameterError(format_validation_error(exc, type(self).__name__)) from None

    def replace(self, **changes: Any):
        """A validated copy with some fields changed (nested models may be given as dicts)."""
        data = self.model_dump()
        for key, value in changes.items():
            if key not in type(self).model_fields:
                raise ParameterError(
                    f"{type(self).__name__}.{key}: unknown field; valid fields are "
                    f"{sorted(type(self).model_fields)}"
                )
            if isinstance(value, BaseModel):
                value = value.model_dump()
            data[key] = value
        return type(self)(**data)
