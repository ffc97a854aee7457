"""The documentation's generated tables match the code, and the docs stay inside the repo."""

import importlib.util
import pathlib
import re
import shutil
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
SCRIPT = ROOT / 'scripts' / 'doc_tables.py'

#: The user documentation: the README, the manuals and the other top-level guides.
DOCS = [ROOT / 'README.md', ROOT / 'CONTRIBUTING.md', ROOT / 'BENCHMARKS.md',
        *sorted((ROOT / 'doc').glob('*.md'))]


def _script():
    """Import ``scripts/doc_tables.py`` as a module."""
    spec = importlib.util.spec_from_file_location('doc_tables', SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _block(path, name):
    """Return the committed text of table ``name`` in ``path``."""
    text = path.read_text()
    begin = text.index(f'<!-- BEGIN generated: {name} -->')
    return text[begin:text.index(f'<!-- END generated: {name} -->')]


def test_committed_tables_are_what_the_script_writes_now():
    """`doc_tables.py --check` finds every table as the code and an offline run give it."""
    proc = subprocess.run([sys.executable, str(SCRIPT), '--check'], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_check_names_a_table_that_differs(tmp_path):
    """A hand edit inside a generated table is reported, naming the file and the table."""
    doc_tables = _script()
    for path in {path for path, _ in doc_tables.TABLES.values()}:
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / path, tmp_path / path)
    readme = tmp_path / 'README.md'
    text = readme.read_text()
    row = next(line for line in text.splitlines() if line.startswith('| `loop tank --offline`'))
    readme.write_text(text.replace(row, row.replace('PASS', 'FAIL', 1)))
    assert doc_tables.stale(tmp_path) == [('README.md', 'scenarios')]
    assert doc_tables.write(tmp_path) == [('README.md', 'scenarios')]
    assert readme.read_text() == text


def test_input_range_table_holds_ranges():
    """The range table gives each input its range, not a scenario's results."""
    table = _block(ROOT / 'doc' / 'plant.md', 'input_ranges')
    assert '| `tank` | `inflow` | [0, 10] m^3/s | `max_inflow`' in table
    assert '| `table` | `force` | [-10000, 10000] N | `max_force`' in table
    assert '| `lti` | `u` | [-1000000, 1000000] | `max_inputs`' in table
    assert 'overshoot' not in table and 'PASS' not in table


def test_every_shipped_scenario_is_in_the_readme():
    """Each config/scenario_<name>.yaml has its row of results in the README."""
    table = _block(ROOT / 'README.md', 'scenarios')
    names = [p.stem[len('scenario_'):] for p in (ROOT / 'config').glob('scenario_*.yaml')]
    assert len(names) >= 6
    for name in names:
        assert f'| `loop {name} --offline` |' in table, name


def test_links_stay_inside_the_repository():
    """No relative link of the docs points outside the repository."""
    for doc in DOCS:
        for target in re.findall(r'\]\(([^)#\s]+)', doc.read_text()):
            if re.match(r'[a-z]+:', target):
                continue
            resolved = (doc.parent / target).resolve()
            assert resolved.is_relative_to(ROOT), f'{doc.name}: link {target}'
        assert '../shared' not in doc.read_text(), doc.name


def test_no_issue_numbers_in_the_prose():
    """The README and the manuals cite no issue numbers a reader cannot look up."""
    for doc in [ROOT / 'README.md', *sorted((ROOT / 'doc').glob('*.md'))]:
        found = re.findall(r'(?i)\bissues? #?\d+|(?<![\w&])#\d+\b', doc.read_text())
        assert not found, f'{doc.name}: {found}'
