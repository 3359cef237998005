"""ROS domain ids: one owner each (tests/support/domains.py), no module on another's id."""
import ast
import glob
import os

from support.domains import DOMAINS, owners

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def literal_domain_ids(path):
    """Integers assigned to names containing DOMAIN (also inside dicts and tuples)."""
    with open(path, encoding='utf-8') as f:
        tree = ast.parse(f.read(), filename=path)
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign):
            names = [t.id for t in node.targets if isinstance(t, ast.Name)]
            if any('DOMAIN' in n.upper() for n in names):
                # An index into the table (DOMAINS['x'][0]) is not an id.
                indices = {id(s.slice) for s in ast.walk(node.value)
                           if isinstance(s, ast.Subscript)}
                found |= {c.value for c in ast.walk(node.value)
                          if isinstance(c, ast.Constant) and type(c.value) is int
                          and id(c) not in indices}
    return found


def test_every_id_has_one_owner_and_is_a_valid_domain():
    clashes = {i: mods for i, mods in owners().items() if len(mods) > 1}
    assert not clashes
    assert all(0 <= i <= 232 for ids in DOMAINS.values() for i in ids)


def test_literal_ids_in_tests_and_benchmarks_do_not_clash():
    table = owners()
    users = {}
    for path in glob.glob(os.path.join(REPO, 'tests', '**', '*.py'), recursive=True) + glob.glob(
            os.path.join(REPO, 'benchmarks', '*.py')):
        module = os.path.splitext(os.path.basename(path))[0]
        if module in ('domains', 'test_domains'):
            continue
        for i in literal_domain_ids(path):
            users.setdefault(i, set()).add(module)
            assert module in table.get(i, [module]), \
                f'{module} uses domain {i}, which tests/support/domains.py gives to {table[i]}'
    shared = {i: sorted(m) for i, m in users.items() if len(m) > 1}
    assert not shared, f'domain ids used by more than one module: {shared}'


def test_the_scan_sees_the_forms_in_use(tmp_path):
    # The check above can only fail if the scan finds ids; make sure it reads each form.
    src = tmp_path / 'mod.py'
    src.write_text("DOMAIN = 7\nDOMAIN_ID = 8\nDOMAINS = {'a': 9, 'b': (10, 11)}\nOTHER = 12\n"
                   "RIG_DOMAIN = DOMAINS['b'][1]\n")
    assert literal_domain_ids(str(src)) == {7, 8, 9, 10, 11}
