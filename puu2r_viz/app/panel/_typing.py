"""When a number sent by the browser is taken: ``TypedInput``, the panel's commit rule.

viser 1.1.1's client sends a slider's track and its number box through one ``setValue``
and reports neither Enter nor leaving a box; a box sends every keystroke (``300`` arrives
as 3, 30, 300; the key '.' sends nothing). The page therefore runs a small reporter
(``_reporter.js``, mounted by ``install``) that sends, on a channel uuid no GUI element
has, where each value came from (the track or the box), every key edited into a box,
Enter or leaving the box (a commit, with the text shown), and when the page has drawn its
scene. The rule:

- a value from a slider's track (or a number box's arrows) is taken when it arrives; a
  drag's values are coalesced to the newest (``Component.callback``);
- a typed value is taken at once on Enter or when the person leaves the box, else after a
  pause following the last key of that box: ``SETTLE_SECONDS``, or ``PACE_FACTOR`` times
  the client's measured key gap when that is longer (a page whose keys are *measured* to
  arrive slowly waits longer; nobody else does), at most ``SETTLE_MAX``; a value whose
  source is unknown (a client without the reporter) follows the typed rule;
- the page times that pause itself and reports its end (``s``): it sees its keys when they
  happen, while the server sees them when they arrive, and on a busy machine (the server's
  event loop starved, the page's keys queued) two keys 0.3 s apart can arrive 1 s apart,
  which let a prefix run. The page's timer also waits again when it fires late (the page
  was starved: a key may be queued behind it). The server times the pause only for a
  client without the reporter, and as a fallback (``PAGE_GRACE`` past ``SETTLE_MAX``);
- a value the page sends after the person left the box, other than what the box showed
  (viser clamps an out-of-range number on blur: '3' in a 100-2000 mm box becomes 100), is
  not the person's: it is never taken and the box shows what runs;
- a typed value that would be refused is refused (the notification quotes it) on a
  commit, or after the longer ``refuse`` pause; it stays in its box until the person
  leaves the box (or ``RESTORE_SECONDS`` pass without a key), then the box shows what runs.
"""

from __future__ import annotations

import itertools
import logging
import math
import statistics
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

log = logging.getLogger("puu2r_viz.app")

CHANNEL = "puu2r-input-reports"
"""The uuid the page's reporter sends to (no GUI element has it)."""
SETTLE_SECONDS = 0.75
"""The pause after the last key before a typed number is taken (s), at a person's pace
(keys 0.3-0.5 s apart): within the second after the last key. The page times it from its
keys' own time stamps, so a busy machine's late key delivery does not shorten the gaps
(timed on the keys' arrival at the server, 0.7 s had let a prefix through at load 14).
Programmatic assignments (``handle.value = v``) apply at once."""
PACE_FACTOR = 1.6
"""The pause as a multiple of the client's key gap (its median, or the longest gap of the
number being typed, whichever is longer)."""
SETTLE_MAX = 8.0
"""The longest pause (s), whatever the pace."""
GAP_MAX = 5.0
"""A gap between two keys of one box longer than this (s) starts a new number."""
PACE_KEYS = 8
"""Key gaps of a client kept to measure its pace."""
REFUSE_EXTRA = 1.5
"""How much longer than the pause (s) a value that would be refused waits before it is
refused (a prefix such as '3' of '300' mm may be on its way to a good number)."""
RESTORE_SECONDS = 15.0
"""How long a refused value stays in its box after the last key (s) when the page cannot
say that the person left the box; then the box shows what runs again."""
PAGE_GRACE = 2.0
"""For a page with the reporter (which reports the end of its pause): how long past
``SETTLE_MAX`` after the last key (s) the server takes a value the page said nothing of."""
PAGE_LATE = 0.2
"""The page's timer fired this late (s): the page was starved, it waits ``PAGE_RECHECK`` s
more (at most ``PAGE_RECHECKS`` times) so that keys queued meanwhile are seen first."""
PAGE_RECHECK = 0.25
PAGE_RECHECKS = 3
HOVER_SECONDS = 0.15
"""The page reports the pointer's moves over a GUI image at most this often (s)."""
INFLIGHT_SECONDS = 1.0
"""How long a value message counts as being taken (s) if no callback follows it (viser
calls none for an unchanged value): the box is not written into meanwhile."""


def typed_text(value: Any) -> str:
    """A number as the person typed it (``3.0`` -> '3', ``0.5`` -> '0.5')."""
    if isinstance(value, float):
        return f"{value:.12g}"
    return str(value)


def reporter_html() -> str:
    """The HTML element that runs the page's reporter (``_reporter.js``) once mounted: an
    image that fails to load runs its ``onerror`` (viser renders HTML as markup; a
    ``<script>`` in it would not run)."""
    import html

    js = Path(__file__).with_name("_reporter.js").read_text(encoding="utf-8")
    for name, value in (("CHANNEL", CHANNEL), ("SETTLE", SETTLE_SECONDS),
                        ("PACE_FACTOR", PACE_FACTOR), ("SETTLE_MAX", SETTLE_MAX),
                        ("GAP_MAX", GAP_MAX), ("PACE_KEYS", PACE_KEYS), ("LATE", PAGE_LATE),
                        ("RECHECK", PAGE_RECHECK), ("RECHECKS", PAGE_RECHECKS),
                        ("HOVER", HOVER_SECONDS)):
        js = js.replace(f"__{name}__", str(value))
    return (f'<img alt="" src="data:," style="display:none" '
            f'onerror="{html.escape(js, quote=True)}">')


def _uuid(target: Any) -> str:
    return str(getattr(getattr(target, "_impl", None), "uuid", ""))


@dataclass
class _Client:
    """What one page reported: its key gaps, each control's source and commits."""

    gaps: deque[float] = field(default_factory=lambda: deque(maxlen=PACE_KEYS))
    last_key: dict[str, float] = field(default_factory=dict)
    longest: dict[str, float] = field(default_factory=dict)
    source: dict[str, str] = field(default_factory=dict)
    commit: dict[str, float] = field(default_factory=dict)
    left: set[str] = field(default_factory=set)
    settled: dict[str, tuple[float, float]] = field(default_factory=dict)
    """Per box: the value the page said had settled, and when that report arrived (s)."""
    reporter: bool = False

    def key(self, uuid: str, now: float) -> None:
        last = self.last_key.get(uuid)
        gap = None if last is None else now - last
        if gap is None or gap > GAP_MAX:
            self.longest[uuid] = 0.0
        else:
            self.gaps.append(gap)
            self.longest[uuid] = max(self.longest.get(uuid, 0.0), gap)
        self.last_key[uuid] = now
        self.left.discard(uuid)
        self.settled.pop(uuid, None)

    def pace(self, uuid: str) -> float:
        """The key gap (s) the pause follows: the client's median, or this number's longest."""
        typical = statistics.median(self.gaps) if self.gaps else 0.0
        return max(typical, self.longest.get(uuid, 0.0))


def _image_click(size: str, at: str) -> tuple[tuple[int, int], float, float] | None:
    """An "i" report's 'WxH' and 'FX FY' -> ((height, width) of the image's natural size in
    pixels, fx, fy: the fractions of its width and height from its top left); None if
    malformed."""
    try:
        w, h = (int(v) for v in size.split("x"))
        fx, fy = (float(v) for v in at.split())
    except ValueError:
        return None
    return (h, w), fx, fy


class _PageReports:
    """The page's reports that are not about typing: its scene drawn ('r'), a click on a
    GUI image ('i') and the pointer over one ('m'). Called under ``TypedInput``'s lock.

    Attributes
    ----------
    ready_callbacks
        called once, in order, in a thread of their own, when the first
        page has drawn its scene.
    image_callbacks
        ``cb(client_id, (height, width), fx, fy)``, in a thread, per click on a GUI image
        (``_image_click``).
    hover_callbacks
        the same for the pointer over a GUI image, ``cb(client_id, None, 0, 0)`` when it
        left; in the order the page sent them, in one thread of their own.
    """

    def __init__(self) -> None:
        self.ready_callbacks: list[Callable[[], None]] = []
        self.image_callbacks: list[Callable[[Any, tuple[int, int], float, float], None]] = []
        self.hover_callbacks: list[Callable[[Any, tuple[int, int] | None, float, float],
                                            None]] = []
        self._hovers = ThreadPoolExecutor(1, thread_name_prefix="puu2r-hover")  # in order
        self._ready = False

    @property
    def ready(self) -> bool:
        """Whether a page has reported its scene drawn."""
        return self._ready

    def _page_report(self, client_id: Any, kind: str, uuid: str, arg: str) -> None:
        if kind == "i" and (click := _image_click(uuid, arg)):  # "i WxH FX FY"
            for cb in list(self.image_callbacks):
                _timer(0.0, lambda cb=cb: cb(client_id, *click))
        elif kind == "m":  # "m WxH FX FY" over an image, "m" off it
            at = _image_click(uuid, arg) if uuid else (None, 0.0, 0.0)
            if at is not None:
                for cb in list(self.hover_callbacks):
                    self._hovers.submit(cb, client_id, *at)
        elif kind == "r":
            ready, self._ready = not self._ready, True
            if ready:  # in their order, in one thread
                _timer(0.0, lambda: [cb() for cb in list(self.ready_callbacks)])


class TypedInput(_PageReports):
    """The commit rule for values sent by the page (see the module); thread safe.

    Attributes
    ----------
    settle_seconds
        the shortest pause (s), ``SETTLE_SECONDS``; 0 applies every value
        at once. restore_seconds: ``RESTORE_SECONDS``. The page's other reports:
        ``_PageReports``.
    """

    def __init__(self) -> None:
        super().__init__()
        self.settle_seconds = SETTLE_SECONDS
        self.restore_seconds = RESTORE_SECONDS
        self._lock = threading.Lock()
        self._clients: dict[Any, _Client] = {}
        self._pending: dict[int, int] = {}
        self._gens = itertools.count(1)
        self._wake: dict[tuple[Any, str], Callable[[], None]] = {}
        self._arrived: dict[str, float] = {}
        self._serial: dict[int, tuple[threading.RLock, list[int]]] = {}
        self._taken: dict[int, tuple[Any, float]] = {}
        """Per box: the typed value last taken and when (s, time.time())."""

    # ------------------------------------------------------------------ the page's reports
    def install(self, gui: Any) -> Any:
        """Add the reporter to ``gui`` (the panel's root, so it is always mounted)."""
        return gui.add_html(reporter_html())

    def watch(self, server: Any) -> None:
        """See every GUI value message of ``server``'s clients, repeats included, and the
        reporter's channel, through viser's message handler registry
        (``_websock_server.register_handler``, viser 1.1.1); without it values follow the
        typed rule on their update times."""
        try:
            from viser._messages import GuiUpdateMessage

            server._websock_server.register_handler(GuiUpdateMessage, self._on_message)
        except Exception:  # noqa: BLE001  another viser: fall back to update timestamps
            log.warning("cannot see the page's key messages; typed values settle on changes")
        try:
            server.on_client_disconnect(lambda c: self._forget(c.client_id))
        except Exception:  # noqa: BLE001
            pass

    def _forget(self, client_id: Any) -> None:
        with self._lock:
            self._clients.pop(client_id, None)

    def _client(self, client_id: Any) -> _Client:
        c = self._clients.get(client_id)
        if c is None:
            c = self._clients[client_id] = _Client()
        return c

    def _on_message(self, client_id: Any, msg: Any) -> None:
        updates = getattr(msg, "updates", None) or {}
        if "value" not in updates:
            return
        uuid, now = str(msg.uuid), time.time()
        if uuid == CHANNEL:
            self.report(client_id, str(updates["value"]), now)
            return
        with self._lock:
            c = self._client(client_id)
            self._arrived[uuid] = now
            if c.source.get(uuid, "?") != "track" and not c.reporter:
                c.key(uuid, now)  # without the reporter, a value message is all we see

    def report(self, client_id: Any, text: str, now: float | None = None) -> None:
        """One report of a page's reporter (see ``_reporter.js``)."""
        now = time.time() if now is None else now
        kind, _, rest = text.partition(" ")
        uuid, _, arg = rest.partition(" ")
        wake = None
        with self._lock:
            c = self._client(client_id)
            c.reporter = True
            if kind == "v":
                c.source[uuid] = arg if arg in ("box", "track", "left") else "?"
                self._arrived[uuid] = now
            elif kind == "k":
                c.key(uuid, now)
            elif kind in ("c", "l"):
                try:  # "l": left with no number in the box (nan matches no value)
                    c.commit[uuid] = float(arg) if kind == "c" else math.nan
                except ValueError:
                    return
                c.left.add(uuid)
                wake = self._wake.get((client_id, uuid))
            elif kind == "s":  # "s UUID TEXT PAUSE": no key for PAUSE s after TEXT
                text, _, pause = arg.partition(" ")
                try:
                    value, waited = float(text), float(pause)
                except ValueError:
                    return
                if waited >= self.settle_seconds - 1e-9:  # the page waited our pause
                    c.settled[uuid] = (value, now)
                    wake = self._wake.get((client_id, uuid))
            else:
                self._page_report(client_id, kind, uuid, arg)
        if wake is not None:
            _timer(0.0, wake)

    def paged(self, client_id: Any) -> bool:
        """Whether the client runs the page's reporter (it has sent a report)."""
        with self._lock:
            c = self._clients.get(client_id)
            return c is not None and c.reporter

    def settled_for(self, client_id: Any, target: Any, now: float) -> float | None:
        """How long ago (s) the page reported that ``target``'s value settled; None if it
        has not (or said so of another value)."""
        with self._lock:
            c = self._clients.get(client_id)
            got = None if c is None else c.settled.get(_uuid(target))
        if got is None or not _same(got[0], getattr(target, "value", None)):
            return None
        return now - got[1]

    # ------------------------------------------------------------------ the rule
    def source(self, event: Any) -> str:
        """'track' (take it now), 'typed' (hold it), 'program' (no client: take it now) or
        'left' (sent by the page after the person left the box, other than what it showed:
        viser's clamp of an out-of-range number; never taken, the box shows what runs)."""
        target = getattr(event, "target", None)
        value = getattr(target, "value", None)
        client = getattr(event, "client", None)
        if (self.settle_seconds <= 0 or client is None or isinstance(value, bool)
                or not isinstance(value, (int, float))):
            return "program"
        with self._lock:
            c = self._clients.get(getattr(client, "client_id", None))
            src = c.source.get(_uuid(target), "?") if c is not None else "?"
        return src if src in ("track", "left") else "typed"

    def pauses(self, client_id: Any, target: Any) -> tuple[float, float, float, str]:
        """(last key time, settle, refuse pauses (s), done) of the number in ``target``;
        done: 'commit' (the page said Enter or left the box on this value), 'empty' (the
        box was left with no number in it) or ''."""
        uuid = _uuid(target)
        with self._lock:
            c = self._client(client_id)
            last, pace = c.last_key.get(uuid, 0.0), c.pace(uuid)
            want = c.commit.get(uuid)
            left = uuid in c.left
        last = max(last, float(getattr(target, "update_timestamp", 0.0)))
        settle = min(max(self.settle_seconds, PACE_FACTOR * pace),
                     max(SETTLE_MAX, self.settle_seconds))
        done = "" if not left else "empty" if want is not None and math.isnan(want) else (
            "commit" if want is None or _same(want, getattr(target, "value", None)) else "")
        return last, settle, settle + REFUSE_EXTRA, done

    def hold(self, event: Any, attempt: Callable[[Any, bool], bool],
             restore: Callable[[], None]) -> bool:
        """Hold a typed number until its commit or pause, then ``attempt(event, final)`` it.

        An attempt that returns False (refused, nothing changed) is tried again with
        ``final`` True on a commit or after the refuse pause (it notifies then); the box
        keeps the value until the person leaves it (or the restore pause passes without a
        key), then ``restore()`` puts it back. A newer value of the same box cancels the
        older one's wait. Returns False if ``event`` is not a typed number (the caller
        applies it now).
        """
        if self.source(event) != "typed":
            return False
        held = _Held(self, event, attempt, restore)
        with self._lock:
            held.gen = next(self._gens)  # never reused: an old hold's timer stays stale
            self._pending[held.key] = held.gen
            self._wake[(held.cid, _uuid(held.target))] = held.check
        _timer(0.0, held.check)
        return True

    def _serial_lock(self, key: int) -> threading.RLock:
        with self._lock:
            return self._serial.setdefault(key, (threading.RLock(), [0]))[0]

    def _took(self, key: int, value: Any) -> None:
        with self._lock:
            self._taken[key] = (value, time.time())

    def _taken_already(self, key: int, target: Any, last_key: float) -> bool:
        """Whether the box's value was taken after its last key (a callback of an older
        message of the same number, run late by viser's thread pool)."""
        with self._lock:
            taken = self._taken.get(key)
        return (taken is not None and taken[1] >= last_key
                and _same(taken[0], getattr(target, "value", None)))

    def _left(self, client_id: Any, target: Any) -> bool:
        with self._lock:
            c = self._clients.get(client_id)
            return c is not None and _uuid(target) in c.left

    def _clear_left(self, client_id: Any, target: Any) -> None:
        with self._lock:
            c = self._clients.get(client_id)
            if c is not None:
                c.left.discard(_uuid(target))
                c.commit.pop(_uuid(target), None)

    def _current(self, key: int, gen: int) -> bool:
        with self._lock:
            return self._pending.get(key) == gen

    def _done(self, key: int, gen: int, client_id: Any, target: Any, since: float) -> bool:
        """The held value (arrived by ``since``) is taken (or put back): the box's next
        key starts a new number."""
        uuid = _uuid(target)
        with self._lock:
            if self._pending.get(key) != gen:
                return False
            del self._pending[key]
            self._wake.pop((client_id, uuid), None)
            c = self._clients.get(client_id)
            if c is not None:
                c.last_key.pop(uuid, None)
                c.commit.pop(uuid, None)
                c.left.discard(uuid)
                c.settled.pop(uuid, None)
        self._settled(uuid, since)
        return True

    def newest(self, target: Any) -> Callable[[Callable[[], Any]], None]:
        """For a value taken at once: ``run(apply)`` applies it under the control's own
        lock, unless a newer value of the control has arrived meanwhile (a drag's values
        are coalesced to the newest; the last always runs)."""
        key, since = id(target), time.time()
        with self._lock:
            lock, seq = self._serial.setdefault(key, (threading.RLock(), [0]))
            seq[0] += 1
            mine = seq[0]

        def run(apply: Callable[[], Any]) -> None:
            with lock:
                if seq[0] == mine:
                    apply()
                    self._took(key, getattr(target, "value", None))
                self._settled(_uuid(target), since)

        return run

    def _settled(self, uuid: str, since: float) -> None:
        """The values of ``uuid`` that arrived by ``since`` are taken (not a later one)."""
        with self._lock:
            if self._arrived.get(uuid, since + 1.0) <= since:
                del self._arrived[uuid]

    def release(self, handle: Any) -> None:
        """The value that just arrived in ``handle`` was not taken (refused, or its command
        failed): it is no longer in flight, so the control can show what runs again."""
        with self._lock:
            self._arrived.pop(_uuid(handle), None)

    def pending(self, handle: Any = None) -> bool:
        """Whether a value sent by the page (of ``handle``, or of any box) is not yet taken
        (held, or just arrived): showing the state there would overwrite it."""
        now = time.time()
        with self._lock:
            if handle is None:
                return bool(self._pending)
            arrived = self._arrived.get(_uuid(handle))
            return id(handle) in self._pending or (
                arrived is not None and now - arrived < INFLIGHT_SECONDS)

    def taken_at(self, handle: Any) -> float:
        """When the page's last value of ``handle`` was taken (s, time.time(); 0: never)."""
        with self._lock:
            taken = self._taken.get(id(handle))
        return 0.0 if taken is None else taken[1]

    def entering(self, handle: Any) -> Callable[[], None]:
        """A value of ``handle`` set by the program is being taken: in flight until the
        returned ``done()`` (so that no view writes the older state into it meanwhile)."""
        uuid, since = _uuid(handle), time.time()
        with self._lock:
            self._arrived[uuid] = since

        def done() -> None:
            self._took(id(handle), getattr(handle, "value", None))
            self._settled(uuid, since)

        return done


class _Held:
    """One typed value held by ``TypedInput.hold``: its checks (on a timer or a commit)."""

    def __init__(self, typing: TypedInput, event: Any, attempt: Callable[[Any, bool], bool],
                 restore: Callable[[], None]):
        self.typing, self.event, self.attempt, self.restore = typing, event, attempt, restore
        self.target = event.target
        self.cid = getattr(event.client, "client_id", None)
        self.key, self.since, self.gen = id(self.target), time.time(), 0
        self.refused = False
        self.value = getattr(self.target, "value", None)
        self.busy = typing._serial_lock(self.key)  # a wake and timers: one check at a time

    def check(self) -> None:
        with self.busy:
            self._step()

    def _done(self) -> bool:
        return self.typing._done(self.key, self.gen, self.cid, self.target, self.since)

    def _step(self) -> None:
        t = self.typing
        if not t._current(self.key, self.gen):
            return  # a newer value of this box has its own check
        last, settle, refuse, done = t.pauses(self.cid, self.target)
        now = time.time()
        age, committed = now - last, done == "commit"
        settled = t.settled_for(self.cid, self.target, now)
        if t.paged(self.cid):  # the page says when its pause ended; ours is a fallback
            settle = max(t.settle_seconds, SETTLE_MAX) + PAGE_GRACE
            refuse = settle + REFUSE_EXTRA
        if done == "empty":  # nothing to take: the box shows what runs again
            if self._done():
                self.restore()
        elif self.refused:
            if not _same(self.value, getattr(self.target, "value", None)):
                # a newer value is in the box: its own hold follows (and takes its commit);
                # if none does (the program wrote the box), this one ends quietly
                if age >= t.restore_seconds - 1e-3:
                    self._done()
                else:
                    _timer(t.restore_seconds - age, self.check)
                return
            if committed or t._left(self.cid, self.target) or (
                    age >= max(t.restore_seconds, refuse) - 1e-3):
                if self._done():
                    self.restore()
            else:
                _timer(t.restore_seconds - age, self.check)
        elif t._taken_already(self.key, self.target, last):  # a late callback of a taken value
            self._done()
        elif committed or settled is not None or age >= settle - 1e-3:
            final = (committed or age >= refuse - 1e-3
                     or (settled is not None and settled >= REFUSE_EXTRA - 1e-3))
            if self.attempt(self.event, final):
                t._took(self.key, getattr(self.target, "value", None))
                self._done()
            else:
                self.refused = final
                if final and committed:
                    t._clear_left(self.cid, self.target)  # leaving it later restores it
                wait = refuse - age if settled is None else min(refuse - age,
                                                                REFUSE_EXTRA - settled)
                _timer(t.restore_seconds if final else wait, self.check)
        else:
            _timer(settle - age, self.check)


def _same(a: float, b: Any) -> bool:
    try:
        return abs(float(a) - float(b)) <= 1e-9 * max(1.0, abs(float(a)))
    except (TypeError, ValueError):
        return False


def _timer(seconds: float, fn: Callable[[], None]) -> None:
    t = threading.Timer(max(seconds, 0.0), fn)
    t.daemon = True
    t.start()


__all__ = ["CHANNEL", "RESTORE_SECONDS", "SETTLE_SECONDS", "TypedInput", "reporter_html",
           "typed_text"]
