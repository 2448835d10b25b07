"""A campaign's output folder as it runs: ``campaign.json`` and one ``samples/NNNNN.json`` per finished sample.

Each record is written atomically as its sample finishes, so an interrupted
campaign keeps what it finished and ``resume`` computes only what is missing.
A sample file that is not a complete record of this campaign (a damaged
file, a missing field, a record of another campaign) stops ``resume`` with a
:class:`~uvms_pin.errors.CampaignError` that names the file, the line or
field, and the fix: nothing in the folder is overwritten or ignored silently.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..errors import CampaignError, ParameterError
from .report import write_bytes
from .spec import Campaign, identity_of
from .worker import RECORD_FORMAT

__all__ = ["prepare_out", "record_path", "write_record", "read_record", "identity_differences"]

#: The fields of a record, by the type each must have.
_FIELDS = {"format": str, "fingerprint": str, "index": int, "seed": int, "parameters": dict, "status": str,
           "message": str, "controllers": dict}
#: The numbers of a complete run's record.
_RUN_NUMBERS = ("rmse_x", "rmse_y", "rmse_z", "rmse_norm", "peak_voltage")


def prepare_out(campaign: Campaign, out: Path, resume: bool) -> dict:
    """Check ``out``, write ``campaign.json``, and read back the records of finished samples (``resume``).

    Returns
    -------
    dict index -> record
        The records of this campaign found in ``out/samples`` (empty without
        ``resume``); records of samples beyond ``campaign.n_samples``, and of
        samples whose worker died on every attempt (``"lost"``: they run
        again), are left out (and kept on disk until replaced).

    Raises
    ------
    ParameterError
        ``out`` holds samples and ``resume`` is False.
    CampaignError
        ``out`` holds samples of another campaign (the message names the
        fields that differ, :func:`identity_differences`), or a sample file
        that is damaged or incomplete (:func:`read_record`).
    """
    sdir = out / "samples"
    existing = sorted(sdir.glob("[0-9]*.json")) if sdir.is_dir() else []
    if existing and not resume:
        raise ParameterError(f"{out} already holds {len(existing)} finished samples; pass resume=True "
                             "(--resume) to complete that campaign, or choose an empty folder")
    sdir.mkdir(parents=True, exist_ok=True)
    meta = out / "campaign.json"
    accepted = {campaign.fingerprint}
    if resume and meta.is_file():
        accepted |= _same_campaign(campaign, meta, out)
    write_bytes(meta, json.dumps({"fingerprint": campaign.fingerprint, "campaign": campaign.to_dict(),
                                   "base_scenario": campaign.base_dict}, indent=2).encode())
    records = {}
    for path in existing:
        rec = read_record(path, campaign, accepted)
        if rec["fingerprint"] != campaign.fingerprint:    # the same campaign under an earlier fingerprint
            rec["fingerprint"] = campaign.fingerprint
            write_record(out, rec)
        if rec["index"] < campaign.n_samples and not rec.get("lost"):   # a lost sample is run again
            records[rec["index"]] = rec
    return records


def _same_campaign(campaign: Campaign, meta: Path, out: Path) -> set:
    """The fingerprints of ``out``'s samples that ``campaign`` may resume (raises if it is another campaign)."""
    try:
        old = json.loads(meta.read_text())
        theirs = identity_of(old["campaign"], old["base_scenario"])
        fingerprint = old["fingerprint"]
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return set()                                  # damaged: the sample files' fingerprints decide
    if fingerprint == campaign.fingerprint:
        return set()
    diffs = identity_differences(theirs, campaign.identity())
    if diffs:
        shown = "; ".join(diffs[:6]) + (f"; and {len(diffs) - 6} more" if len(diffs) > 6 else "")
        raise CampaignError(
            f"{out} holds samples of another campaign: {shown}. Resuming needs every setting that decides a "
            "sample's result unchanged (the seed, the sampled distributions, the controllers, t_from and the "
            "base scenario; the name, the sample count and threshold_mm may change): undo the change, or "
            "write to another folder")
    return {fingerprint}          # the same settings, fingerprinted by an earlier version


def identity_differences(theirs: dict, ours: dict) -> list:
    """``"<field>: <theirs> in the folder, <ours> now"`` for every field of two identities that differs.

    Fields are named as in a campaign file (``disturbance.magnitude``,
    ``campaign.seed``, values in TOML form); those of the base scenario read
    ``scenario simulation.duration``.
    """
    a, b = _fields(theirs), _fields(ours)
    out = []
    for key in sorted(set(a) | set(b), key=lambda k: (k.startswith("scenario "), k)):
        if a.get(key, _ABSENT) != b.get(key, _ABSENT):
            out.append(f"{key}: {_show(a.get(key, _ABSENT))} in the folder, {_show(b.get(key, _ABSENT))} now")
    return out


_ABSENT = object()


def _fields(identity: dict) -> dict:
    """An identity by field: ``table.key`` for the campaign's tables, ``scenario <dotted key>`` for the base."""
    out = {}
    for table, content in identity.items():
        if table == "scenario":
            out.update(_leaves(content.get("base", {}), "scenario "))
        elif isinstance(content, dict):
            out.update({f"{table}.{key}": value for key, value in content.items()})
        else:
            out[table] = content
    return out


def _show(value) -> str:
    if value is _ABSENT:
        return "not set"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {json.dumps(v)}" for k, v in value.items()) + " }"
    return json.dumps(value)


def _leaves(d, path: str) -> dict:
    """Every leaf of nested dicts, by dotted path after ``path`` (lists are leaves)."""
    if isinstance(d, dict) and d:
        return {k: v for key, x in d.items()
                for k, v in _leaves(x, f"{path}{'' if path.endswith(' ') else '.'}{key}").items()}
    return {path: d}


def read_record(path: Path, campaign: Campaign, fingerprints=None) -> dict:
    """The record in the sample file ``path``, checked to be a complete record of ``campaign``.

    Parameters
    ----------
    path : Path
        ``samples/NNNNN.json``.
    campaign : Campaign
    fingerprints : set of str, optional
        Fingerprints accepted (default: the campaign's).

    Raises
    ------
    CampaignError
        The file is not valid JSON (the message gives the line), lacks a
        field or holds one of the wrong type or value, or belongs to another
        campaign; each message names the file and says what to do.
    """
    fingerprints = {campaign.fingerprint} if fingerprints is None else fingerprints
    redo = "delete it and rerun with --resume (resume=True) to compute that sample again"
    try:
        text = path.read_text(encoding="utf-8")
        rec = json.loads(text)
    except UnicodeDecodeError as exc:
        raise CampaignError(f"{path}: not a text file (byte {exc.start}); the sample file is damaged: "
                            f"{redo}") from None
    except json.JSONDecodeError as exc:
        raise CampaignError(f"{path}, line {exc.lineno}, column {exc.colno}: not valid JSON ({exc.msg}); "
                            f"the sample file is damaged or incomplete: {redo}") from None
    if not isinstance(rec, dict):
        raise CampaignError(f"{path}, line 1: holds a JSON {type(rec).__name__}, not a sample record; {redo}")

    def bad(key: str, what: str) -> CampaignError:
        line = _line_of(text, key)
        where = f"{path}, line {line}" if line else str(path)
        return CampaignError(f"{where}: {what}; the sample file is damaged or was edited: {redo}")

    for key, kind in _FIELDS.items():
        if key not in rec:
            raise bad(key, f"the field {key!r} is missing")
        if not isinstance(rec[key], kind) or isinstance(rec[key], bool):
            raise bad(key, f"{key!r} must be a JSON {_JSON_NAMES[kind]}, got {json.dumps(rec[key])[:60]}")
    if rec["format"] != RECORD_FORMAT:
        raise bad("format", f"a record of format {rec['format']!r}, this version reads {RECORD_FORMAT!r} "
                            "(written by another version of uvms_pin)")
    if rec["fingerprint"] not in fingerprints:
        raise bad("fingerprint", f"belongs to another campaign (fingerprint {rec['fingerprint']} != "
                                 f"{campaign.fingerprint}); use another folder for this campaign")
    if path.stem.isdigit() and rec["index"] != int(path.stem):
        raise bad("index", f"holds sample {rec['index']}, not sample {int(path.stem)} as its name says")
    if rec["index"] < campaign.n_samples:
        s = campaign.sample(rec["index"])
        if rec["seed"] != s.seed or rec["parameters"] != s.parameters:
            key = "seed" if rec["seed"] != s.seed else "parameters"
            raise bad(key, f"its {key} differ from those this campaign gives sample {rec['index']}")
    if rec["status"] not in ("ok", "failed", "error"):
        raise bad("status", f"status {rec['status']!r} is not one of 'ok', 'failed', 'error'")
    if rec["status"] != "error":
        for label in campaign.controllers:
            run = rec["controllers"].get(label)
            if not isinstance(run, dict) or not isinstance(run.get("status"), str) or "message" not in run:
                raise bad(label, f"the run of {label!r} is missing or lacks its status and message")
            if run["status"] == "complete":
                for k in _RUN_NUMBERS:
                    if not isinstance(run.get(k), (int, float)) or isinstance(run.get(k), bool) \
                            or not math.isfinite(run[k]):
                        raise bad(k, f"the complete run of {label!r} lacks a finite number {k!r}")
    return rec


_JSON_NAMES = {str: "string", int: "integer", dict: "object"}


def _line_of(text: str, key: str) -> int:
    """The line (1-based) where ``"key":`` first appears in ``text``, 0 if nowhere."""
    at = text.find(json.dumps(key) + ":")
    return text.count("\n", 0, at) + 1 if at >= 0 else 0


def record_path(out: Path, index: int) -> Path:
    """``out/samples/NNNNN.json``."""
    return out / "samples" / f"{index:05d}.json"


def write_record(out: Path, rec: dict) -> None:
    """Write a sample's record to its file, atomically."""
    write_bytes(record_path(out, rec["index"]), json.dumps(rec, indent=1).encode())
