"""``webeyetrack admin``: the researcher token is printed once and only its hash is stored."""

from __future__ import annotations

import hashlib

from sqlalchemy import create_engine, text

from webeyetrack.cli import main


def test_create_list_revoke_researcher(tmp_path, capsys):
    assert main(["admin", "--data-dir", str(tmp_path), "create-researcher", "carol"]) == 0
    out = capsys.readouterr().out
    token = out.strip().splitlines()[-1]
    assert token.startswith("wet_r_") and len(token) > 40
    engine = create_engine(f"sqlite:///{tmp_path / 'webeyetrack.sqlite3'}")
    with engine.connect() as c:
        (stored,) = c.execute(text("SELECT token_hash FROM researchers WHERE name = 'carol'")).one()
    engine.dispose()
    assert stored == hashlib.sha256(token.encode()).hexdigest()
    assert main(["admin", "--data-dir", str(tmp_path), "create-researcher", "carol"]) == 2
    assert main(["admin", "--data-dir", str(tmp_path), "list-researchers"]) == 0
    listing = capsys.readouterr().out
    assert "carol" in listing and token not in listing
    assert main(["admin", "--data-dir", str(tmp_path), "revoke-researcher", "carol"]) == 0
    assert main(["admin", "--data-dir", str(tmp_path), "revoke-researcher", "nobody"]) == 2
