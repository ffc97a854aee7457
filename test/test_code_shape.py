"""
The package's code keeps the shape CONTRIBUTING.md asks for: no function over ~60 lines.

A function's length is counted from the line after its docstring (numpydoc docstrings
are long by design) to its last line, blank lines and comments included.
"""

import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parent.parent
#: The longest function body allowed [lines] ("about 60").
MAX_FUNCTION_LINES = 65


def _body_lines(node):
    """Return the lines of a function after its docstring."""
    first = node.body[0]
    has_doc = (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
               and isinstance(first.value.value, str))
    start = first.end_lineno + 1 if has_doc else node.body[0].lineno
    return node.end_lineno - start + 1


def long_functions(root=ROOT / 'dynsim_ros'):
    """Return ``(lines, where)`` of every function longer than the bound."""
    found = []
    for path in sorted(root.rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = _body_lines(node)
                if lines > MAX_FUNCTION_LINES:
                    found.append((lines, f'{path.relative_to(root)}:{node.lineno} {node.name}'))
    return sorted(found, reverse=True)


def test_no_function_is_longer_than_about_60_lines():
    assert long_functions() == []


def test_the_count_sees_a_long_function(tmp_path):
    """A function of 70 statements after its docstring is found; one of 60 is not."""
    body = ''.join(f'    x{i} = {i}\n' for i in range(70))
    (tmp_path / 'long.py').write_text(f'def long():\n    """Doc."""\n{body}\n\n'
                                      'def short():\n    """Doc."""\n'
                                      + ''.join(f'    y{i} = {i}\n' for i in range(60)))
    assert [where.split()[-1] for _, where in long_functions(tmp_path)] == ['long']
