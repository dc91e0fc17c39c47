"""The results of a sweep on disk: a Parquet dataset, one file per finished chunk.

``DIR/_sweep.json``
    The manifest, written (atomically) before the first chunk: the sweep's canonical document
    (spec, base design, files' contents, velosim's version), its SHA-256 digest, the number of
    designs, the chunk size and the columns.
``DIR/part-NNNNNN.parquet``
    Chunk N's designs, one row each, written atomically (a temporary file beside it, renamed
    when whole), its schema metadata holding the spec, the digest and velosim's version, so
    that each file says where it came from even when copied away.

A rerun with the same spec into the same DIR skips the chunks whose file is there and whole
(resume after Ctrl-C or a killed driver: nothing is half-written, so no design is missing or
doubled); another spec, or another velosim version, is refused rather than mixed in.
Files whose names start with ``.`` or ``_`` are ignored by Parquet readers (pyarrow, pandas,
Dask, DuckDB, Spark): the manifest and any temporary file left by a killed driver.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from velosim import __version__
from velosim.errors import DataFileError, ParameterError
from velosim.store.atomic import atomic_path, atomic_write_text
from velosim.sweep.spec import canonical_json

MANIFEST = "_sweep.json"
FORMAT = "velosim-sweep"
#: Files velosim writes into a sweep directory besides the chunks and the manifest.
OWN_FILES = ("stable_region.png",)


def chunk_path(out: Path, index: int) -> Path:
    return out / f"part-{index:06d}.parquet"


def part_files(out: Path) -> list[Path]:
    return sorted(out.glob("part-*.parquet"))


def _manifest(job, n_chunks: int, chunk_size: int) -> dict[str, Any]:
    return {"format": FORMAT, "version": 1, "velosim": __version__, "digest": job.digest,
            "kind": job.spec.kind, "n_designs": job.spec.n_designs, "chunk_size": chunk_size,
            "n_chunks": n_chunks, "varied": [a.name for a in job.spec.axes],
            "sampled": [d.name for d in job.spec.distributions], "document": job.document}


def check_output(out: Path, job, chunk_size: int) -> tuple[int, int, set[int]]:
    """What ``out`` holds of this sweep, without writing anything: (chunk size, number of
    chunks, indices of the finished chunks). `create_output` makes it the sweep's directory
    once the sweep can run (its cluster reached).

    Raises ParameterError (one line) if ``out`` is a file, is not empty and not a sweep
    directory, or holds the results of another spec or another velosim version.
    """
    if out.exists() and not out.is_dir():
        raise ParameterError("--out", str(out), "a directory (it is a file)")
    manifest_path = out / MANIFEST
    if not manifest_path.exists():
        strangers = [p.name for p in out.iterdir() if not p.name.startswith(".")
                     and p.name not in OWN_FILES] if out.exists() else []
        if strangers:
            raise ParameterError("--out", str(out), "an empty or new directory, or one a "
                                 f"sweep wrote (it holds {strangers[0]!r} and no {MANIFEST})")
        return chunk_size, -(-job.spec.n_designs // chunk_size), set()
    try:
        old = json.loads(manifest_path.read_text(encoding="utf-8"))
        if old.get("format") != FORMAT:
            raise ValueError
        chunk_size, n_chunks = int(old["chunk_size"]), int(old["n_chunks"])
    except (OSError, ValueError, KeyError, TypeError):
        raise DataFileError(str(manifest_path), "not a velosim sweep manifest") from None
    if old.get("digest") != job.digest:
        if old.get("velosim") != __version__:
            why = f"velosim {old.get('velosim')}, this is {__version__}"
        else:
            why = "another spec or other base data: " + _difference(old.get("document"),
                                                                   job.document)
        raise ParameterError("--out", str(out), f"a new directory or the one of this "
                             f"sweep: it holds the results of another sweep ({why}); "
                             "choose another --out or remove it")
    return chunk_size, n_chunks, finished_chunks(out, job.digest, n_chunks, chunk_size,
                                                 job.spec.n_designs)


def create_output(out: Path, job, chunk_size: int, n_chunks: int) -> None:
    """Make ``out`` the sweep's directory (after `check_output`): created with its manifest,
    the temporary files of a killed run and the part files that are not this sweep's whole
    chunks removed."""
    manifest_path = out / MANIFEST
    try:
        out.mkdir(parents=True, exist_ok=True)
        if not manifest_path.exists():
            atomic_write_text(manifest_path, json.dumps(_manifest(job, n_chunks, chunk_size),
                                                        indent=1, allow_nan=True))
        for stale in out.glob(".part-*"):   # temporary files of a killed run
            stale.unlink(missing_ok=True)
    except OSError as exc:
        raise ParameterError("--out", str(out), f"a directory velosim can create and "
                             f"write ({exc.strerror})") from None
    finished_chunks(out, job.digest, n_chunks, chunk_size, job.spec.n_designs, remove=True)


def _difference(old: Any, new: Any, path: str = "") -> str:
    """Where two documents first differ, for the refusal message."""
    if isinstance(old, dict) and isinstance(new, dict):
        for key in sorted(set(old) | set(new)):
            if key not in old or key not in new:
                return f"{path}{key} {'added' if key in new else 'removed'}"
            if canonical_json(old[key]) != canonical_json(new[key]):
                return _difference(old[key], new[key], f"{path}{key}.")
    return f"{path.rstrip('.')} changed" if path else "changed"


def finished_chunks(out: Path, digest: str, n_chunks: int, chunk_size: int,
                    n_designs: int, remove: bool = False) -> set[int]:
    """Indices of the chunks whose file is whole and from this sweep (with ``remove``, the
    other part files are deleted: a chunk not whole is computed again)."""
    import pyarrow.parquet as pq

    done = set()
    for path in part_files(out):
        try:
            index = int(path.stem.split("-")[1])
            meta = pq.read_metadata(path)
            rows = min(chunk_size, n_designs - index * chunk_size)
            ok = (0 <= index < n_chunks and meta.num_rows == rows
                  and (meta.metadata or {}).get(b"velosim.sweep.digest") == digest.encode())
        except (ValueError, IndexError, OSError):
            ok = False
        if ok:
            done.add(index)
        elif remove:
            path.unlink(missing_ok=True)   # not written by this sweep's atomic writer: redo
    return done


def write_chunk(out: Path, index: int, table, job) -> None:
    """Write chunk ``index`` atomically, the spec and velosim's version in its metadata."""
    import pyarrow.parquet as pq

    meta = dict(table.schema.metadata or {})
    meta.update({b"velosim.version": __version__.encode(),
                 b"velosim.sweep.digest": job.digest.encode(),
                 b"velosim.sweep.chunk": str(index).encode(),
                 b"velosim.sweep.spec": canonical_json(job.document).encode()})
    with atomic_path(chunk_path(out, index)) as tmp:
        pq.write_table(table.replace_schema_metadata(meta), tmp)


def read_results(out: str | Path, lazy: bool = False):
    """The results in ``out``: a pandas DataFrame ordered by design, or (``lazy``) a
    ``pyarrow.dataset.Dataset`` to filter and read in pieces (or hand to Dask/DuckDB)."""
    import pyarrow.dataset as ds

    files = part_files(Path(out))
    if not files:
        raise DataFileError(str(out), "no sweep results (part-*.parquet) here")
    dataset = ds.dataset([str(f) for f in files], format="parquet")
    if lazy:
        return dataset
    frame = dataset.to_table().to_pandas()
    return frame.sort_values("design", kind="stable").reset_index(drop=True)


def read_manifest(out: str | Path) -> dict[str, Any]:
    path = Path(out) / MANIFEST
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        raise DataFileError(str(path), "no sweep manifest here") from None
