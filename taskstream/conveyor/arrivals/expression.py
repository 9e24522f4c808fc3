"""A small arithmetic expression in the step number t, read without `eval`.

Schedules say things like "0.8, but 0.2 during the lunch break": `0.2 if 120 <= t < 150
else 0.8`. The text is parsed with `ast` and only this much of Python is accepted:
numbers, the name `t`, + - * / // % **, unary - and +, comparisons (chained too),
`and`, `or`, `not`, `x if cond else y`, and the functions min, max and abs. Anything
else is refused at parse time, so an experiment file cannot run code.
"""

from __future__ import annotations

import ast
import math
import operator
from dataclasses import dataclass

MAX_LENGTH = 500

_BINARY = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.FloorDiv: operator.floordiv,
    ast.Mod: operator.mod,
    ast.Pow: operator.pow,
}
_UNARY = {ast.USub: operator.neg, ast.UAdd: operator.pos, ast.Not: operator.not_}
_COMPARE = {
    ast.Lt: operator.lt,
    ast.LtE: operator.le,
    ast.Gt: operator.gt,
    ast.GtE: operator.ge,
    ast.Eq: operator.eq,
    ast.NotEq: operator.ne,
}
_FUNCTIONS = {"min": min, "max": max, "abs": abs}
ALLOWED = "numbers, t, + - * / // % **, comparisons, and/or/not, x if c else y, min, max, abs"


@dataclass(frozen=True)
class StepExpression:
    """An expression in t, the step number counted from 1."""

    text: str

    def __post_init__(self) -> None:
        if not isinstance(self.text, str) or not self.text.strip():
            raise ValueError(f"got {self.text!r}; allowed: an expression in t ({ALLOWED})")
        if len(self.text) > MAX_LENGTH:
            raise ValueError(
                f"got an expression of {len(self.text)} characters; allowed: at most {MAX_LENGTH}"
            )
        try:
            tree = ast.parse(self.text.strip(), mode="eval")
        except SyntaxError as err:
            raise ValueError(f"got {self.text!r}: not an expression ({err.msg})") from None
        _check(tree.body, self.text)

    def __call__(self, t: int) -> float:
        """The value at step t; a ValueError names t where it cannot be computed."""
        return self.values(t, first=t)[0]

    def values(self, steps: int, first: int = 1) -> list[float]:
        """The values at t = first .. steps (parsed once)."""
        body = ast.parse(self.text.strip(), mode="eval").body
        out = []
        for t in range(first, steps + 1):
            try:
                value = _evaluate(body, float(t))
            except (ArithmeticError, ValueError, TypeError) as err:
                raise ValueError(f"{self.text!r} at t = {t}: {err}") from None
            if isinstance(value, complex) or not math.isfinite(value):
                raise ValueError(f"{self.text!r} at t = {t}: gives {value!r}, not a finite number")
            out.append(float(value))
        return out


def _check(node: ast.AST, text: str) -> None:
    """Refuse every node outside the small language."""
    ok = False
    if isinstance(node, ast.Constant):
        ok = isinstance(node.value, (int, float)) and not isinstance(node.value, bool)
    elif isinstance(node, ast.Name):
        ok = node.id == "t"
    elif isinstance(node, ast.BinOp):
        ok = type(node.op) in _BINARY
    elif isinstance(node, ast.UnaryOp):
        ok = type(node.op) in _UNARY
    elif isinstance(node, ast.Compare):
        ok = all(type(op) in _COMPARE for op in node.ops)
    elif isinstance(node, ast.BoolOp | ast.IfExp):
        ok = True
    elif isinstance(node, ast.Call):
        ok = (
            isinstance(node.func, ast.Name)
            and node.func.id in _FUNCTIONS
            and not node.keywords
            and len(node.args) >= (1 if node.func.id == "abs" else 2)
            and (node.func.id != "abs" or len(node.args) == 1)
        )
        if ok:
            for arg in node.args:
                _check(arg, text)
            return
    if not ok:
        piece = ast.get_source_segment(text.strip(), node) or type(node).__name__
        raise ValueError(f"got {text!r}: {piece!r} is not allowed; allowed: {ALLOWED}")
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.expr):
            _check(child, text)


def _evaluate(node: ast.AST, t: float):
    """The value of a checked node at step t (numbers as floats, so ** cannot explode
    into a huge integer: it overflows instead)."""
    if isinstance(node, ast.Constant):
        return float(node.value)
    if isinstance(node, ast.Name):
        return t
    if isinstance(node, ast.BinOp):
        return _BINARY[type(node.op)](_evaluate(node.left, t), _evaluate(node.right, t))
    if isinstance(node, ast.UnaryOp):
        return _UNARY[type(node.op)](_evaluate(node.operand, t))
    if isinstance(node, ast.Compare):
        left = _evaluate(node.left, t)
        for op, right_node in zip(node.ops, node.comparators, strict=True):
            right = _evaluate(right_node, t)
            if not _COMPARE[type(op)](left, right):
                return 0.0
            left = right
        return 1.0
    if isinstance(node, ast.BoolOp):
        values = (_evaluate(v, t) for v in node.values)
        if isinstance(node.op, ast.And):
            return float(all(values))
        return float(any(values))
    if isinstance(node, ast.IfExp):
        return _evaluate(node.body if _evaluate(node.test, t) else node.orelse, t)
    if isinstance(node, ast.Call):
        return float(_FUNCTIONS[node.func.id](*(_evaluate(a, t) for a in node.args)))
    raise ValueError(f"unexpected {type(node).__name__}")  # _check lets none through
