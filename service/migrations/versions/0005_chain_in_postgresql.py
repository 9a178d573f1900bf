"""PostgreSQL chains each evaluation in the database, in its INSERT: the chain's lock is held for one statement and
the commit instead of four round trips of the server's Python (where every return waits for the GIL).

SQLite keeps chaining in ``service.ledger.append`` (its writers are serialised by the database anyway).  The hashes
are the same: SHA-256 of the document's UTF-8 text, and of ``prev \\n kind \\n id \\n record hash``.

Revision ID: 0005
Revises: 0004
"""
from alembic import op

revision = "0005"
down_revision = "0004"
branch_labels = None
depends_on = None


def upgrade() -> None:
    if op.get_bind().dialect.name != "postgresql":
        return
    from service.ledger import GENESIS, LOCK_KEY

    op.execute(f"""
CREATE FUNCTION fitref_chain_evaluation() RETURNS trigger AS $$
DECLARE
  prev text;
  rsha text;
BEGIN
  PERFORM pg_advisory_xact_lock({LOCK_KEY});
  SELECT entry_sha256 INTO prev FROM ledger ORDER BY seq DESC LIMIT 1;
  IF prev IS NULL THEN prev := '{GENESIS}'; END IF;
  rsha := encode(sha256(convert_to(NEW.document, 'UTF8')), 'hex');
  INSERT INTO ledger (kind, record_id, record_sha256, prev_sha256, entry_sha256, created_at)
  VALUES ('evaluation', NEW.id, rsha, prev,
          encode(sha256(convert_to(prev || E'\\n' || 'evaluation' || E'\\n' || NEW.id || E'\\n' || rsha, 'UTF8')), 'hex'),
          now());
  RETURN NULL;
END; $$ LANGUAGE plpgsql""")
    op.execute("CREATE TRIGGER evaluations_chained AFTER INSERT ON evaluations FOR EACH ROW "
               "EXECUTE FUNCTION fitref_chain_evaluation()")


def downgrade() -> None:
    if op.get_bind().dialect.name != "postgresql":
        return
    op.execute("DROP TRIGGER IF EXISTS evaluations_chained ON evaluations")
    op.execute("DROP FUNCTION IF EXISTS fitref_chain_evaluation()")
