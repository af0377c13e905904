"""Start-up (issue 30): the faster Taichi front end that tongue_ti.init installs gives Taichi's
own results: the same source positions in error messages, the same source lines."""
import inspect

import numpy as np
import pytest
import taichi as ti

from tongue_ti import runtime


def test_source_positions_are_taichis_own(monkeypatch):
    # every node of a kernel with short lines: the very text Taichi formats (it wraps only
    # lines longer than 80 columns, where tongue_ti's keeps the line whole)
    from taichi.lang.ast.ast_transformer_utils import ASTTransformerContext

    original = runtime.TAICHI_ORIGINALS["get_pos_info"]
    seen = []

    def both(ctx, node):
        text = runtime._source_position(ctx, node)
        seen.append((original(ctx, node), text))
        return text

    monkeypatch.setattr(ASTTransformerContext, "get_pos_info", both)

    @ti.func
    def positive(v):
        out = 0.0
        if v > 0.0:
            out = v
        return out

    @ti.kernel
    def total(a: ti.types.ndarray()) -> ti.f64:
        s = 0.0
        for i in range(a.shape[0]):
            for k in ti.static(range(2)):
                s += positive(a[i]) * (k + 1)
        return s

    assert total(np.array([1.0, -2.0, 3.0])) == 12.0
    assert len(seen) > 30
    assert [a for a, _ in seen] == [b for _, b in seen]


def test_a_compile_error_still_names_its_line():
    @ti.kernel
    def broken() -> ti.f64:
        return undefined_name_in_a_kernel + 1.0  # noqa: F821

    with pytest.raises(Exception) as err:
        broken()
    text = str(err.value)
    line = inspect.getsourcelines(broken)[1] + 2
    assert f"line {line}, in broken" in text
    assert "return undefined_name_in_a_kernel + 1.0" in text and "^^^" in text


def test_source_lines_are_inspects():
    from taichi.lang import kernel_impl

    assert kernel_impl.getsourcelines is not runtime.TAICHI_ORIGINALS["getsourcelines"]
    first = kernel_impl.getsourcelines(test_source_lines_are_inspects)
    first[0].append("changed by a caller")  # a copy: the memo stays as it was
    assert kernel_impl.getsourcelines(test_source_lines_are_inspects) == \
        inspect.getsourcelines(test_source_lines_are_inspects)
