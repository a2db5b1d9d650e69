"""``icpl db``: apply or revert migrations, show the revision, issue the experimenter token."""

from __future__ import annotations

import argparse
import sys

from server.db.engine import Database, create_db_engine
from server.db.migrate import current_revision, downgrade, head_revision, upgrade
from server.services.experimenter import issue_token
from server.settings import Settings

NAME = "db"
HELP = "Database schema (Alembic migrations) and the experimenter token."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Subcommands of ``icpl db``."""
    parser.add_argument("--database-url", help="overrides ICPL_DATABASE_URL")
    actions = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    up = actions.add_parser("upgrade", help="apply the migrations (to head by default)")
    up.add_argument("revision", nargs="?", default="head")
    down = actions.add_parser("downgrade", help="revert the migrations down to REVISION ('base': all)")
    down.add_argument("revision")
    actions.add_parser("current", help="print the database's revision and the newest one")
    token = actions.add_parser("token", help="issue the experimenter token if none exists")
    token.add_argument("--rotate", action="store_true", help="replace the existing token with a new one")


def run(args: argparse.Namespace) -> int:
    """Run the chosen action."""
    url = args.database_url or Settings().database_url
    if args.action == "upgrade":
        upgrade(url, args.revision)
    elif args.action == "downgrade":
        downgrade(url, args.revision)
    elif args.action == "current":
        print(f"database: {current_revision(url)}  newest: {head_revision()}")
    else:
        upgrade(url)
        database = Database(create_db_engine(url))
        try:
            with database.write() as session:
                token = issue_token(session, rotate=args.rotate)
        finally:
            database.dispose()
        if token is None:
            print("an experimenter token exists; pass --rotate to replace it", file=sys.stderr)
            return 1
        print(f"Experimenter login (shown once; store it): {token}")
    return 0
