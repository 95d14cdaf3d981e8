"""``python -m backend.recorder.backfill``: give every telemetry chunk recorded before envelopes existed (migration
0006) its min/max envelope, so that a zoomed-out review of an old session reads envelopes instead of every
sample. Safe to run while the platform runs and to run again: only chunks without an envelope are touched,
one batch per transaction. The database is the platform's (``REHAB_DATABASE_URL``, else the embedded default).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable

from sqlalchemy import func, select
from sqlalchemy.orm import Session, sessionmaker

from backend.db.models import TelemetryChunk, TelemetryEnvelope
from backend.recorder.chunks import decode_block, encode_envelope, envelope_of

BATCH = 200  # chunks per transaction: about 25 MB of samples read at a time


def _missing(db: Session):
    return (select(TelemetryChunk.id).outerjoin(TelemetryEnvelope, TelemetryEnvelope.chunk_id == TelemetryChunk.id)
            .where(TelemetryEnvelope.chunk_id.is_(None)))


def count_missing(db: Session) -> int:
    return db.scalar(select(func.count()).select_from(_missing(db).subquery())) or 0


def backfill(sessions: sessionmaker, progress: Callable[[int, int], None] | None = None,
             batch: int = BATCH) -> int:
    """Compute and store the envelope of every chunk that has none; returns how many were added.
    ``progress(done, total)`` is called after each batch."""
    with sessions() as db:
        total = count_missing(db)
    done, after = 0, 0
    while True:
        with sessions() as db:
            ids = db.scalars(_missing(db).where(TelemetryChunk.id > after).order_by(TelemetryChunk.id)
                             .limit(batch)).all()
            if not ids:
                break
            rows = db.execute(select(TelemetryChunk.id, TelemetryChunk.data, TelemetryChunk.columns,
                                     TelemetryChunk.n_samples).where(TelemetryChunk.id.in_(ids)))
            for chunk in rows:
                t, block = decode_block(chunk.data, len(chunk.columns), chunk.n_samples)
                db.add(TelemetryEnvelope(chunk_id=chunk.id, data=encode_envelope(envelope_of(t, block))))
            db.commit()
        done, after = done + len(ids), ids[-1]
        if progress is not None:
            progress(done, total)
    return done


def main(argv: list[str] | None = None) -> int:
    from backend.db import create_db_engine, create_session_factory
    from backend.db.migrate import upgrade_head
    from backend.settings import Settings

    parser = argparse.ArgumentParser(prog="python -m backend.recorder.backfill", description=__doc__.split("\n\n")[0])
    parser.add_argument("--database-url", default="", help="SQLAlchemy URL (default: the platform's settings)")
    args = parser.parse_args(argv)
    url = args.database_url or Settings().sqlalchemy_url
    upgrade_head(url)
    engine = create_db_engine(url)
    started = time.monotonic()

    def progress(done: int, total: int) -> None:
        rate = done / max(time.monotonic() - started, 1e-9)
        print(f"\r{done}/{total} chunks ({rate:.0f}/s)", end="", file=sys.stderr, flush=True)

    try:
        added = backfill(create_session_factory(engine), progress)
    finally:
        engine.dispose()
    if added:
        print(file=sys.stderr)
    print(f"{added} chunk envelope{'s' if added != 1 else ''} added" if added
          else "Every chunk already has its envelope; nothing to do.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
