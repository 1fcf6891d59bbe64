"""The house's imports beyond the contracts (pyproject.toml): no module of fusebot reaches
itself through its imports, so each can be read and changed from the floor below it up."""

import grimp


def test_no_import_circle():
    graph = grimp.build_graph("fusebot")
    modules = sorted(m for m in graph.modules if m.startswith("fusebot."))
    circles = sorted({(a, b) for a in modules for b in graph.find_modules_directly_imported_by(a)
                      if b.startswith("fusebot.") and graph.chain_exists(importer=b, imported=a)})
    assert not circles, circles
