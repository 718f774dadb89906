"""When a number typed in the browser is taken: ``TypedInput``, the panel's commit rule.

viser 1.1.1 sends a number box's value on every keystroke and has no commit event (its
client's NumberInput calls ``setValue`` in ``onChange``), so ``300`` arrives as 3, 30, 300
and ``0.5`` as 0, 0 (the key '.'), 0.5; on a busy laptop (software WebGL draws about one
frame per second) those messages arrive seconds apart. The rule, as in every form: a typed
number is taken when the person is done (a pause), never a prefix, and the box is never
written into while the person may still be typing:

- every key message of a box is seen (also those that repeat the number, such as '.'), and
  the pause is measured from the last one, on the server's clock when it arrived;
- the pause follows the number's pace: ``FIRST_PAUSE`` after its first keys (a slow page
  sends keys seconds apart, and a pause cannot tell a prefix from a number yet;
  ``DECIMAL_PAUSE`` for a whole number in a box that takes decimals), then
  ``PACE_FACTOR`` times the longest gap between its keys, at least ``settle_seconds``, at
  most ``SETTLE_MAX``;
- a value that would be refused is refused (the notification quotes what was typed) only
  after a longer pause, and it stays in its box; the box shows what runs again only after
  ``restore_seconds`` without a key (the person has left it).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

log = logging.getLogger("puu2r_viz.app")

SETTLE_SECONDS = 1.0
"""The shortest pause after the last key before a typed number is taken (s), for a number
typed fast (``SHORT_KEYS`` key gaps or more, all short). Programmatic assignments
(``handle.value = v``) apply at once."""
FIRST_PAUSE = 4.0
"""The pause (s) after a number's first keys (fewer than ``SHORT_KEYS`` gaps seen): its
pace is not known yet, and a busy page delivers keys 3 s apart."""
DECIMAL_PAUSE = 7.0
"""The pause (s) after the first keys of a whole number in a box that takes decimals: the
key '.' sends nothing (``2.`` is the number 2), so on a busy page the message after ``2``
may come two key gaps (6 s) later."""
SHORT_KEYS = 3
"""Key gaps of one number after which its own pace sets the pause."""
REFUSE_SECONDS = 3.0
"""The shortest pause before a typed value that would be refused is refused (s); it is
at least 2 s more than the commit pause."""
RESTORE_SECONDS = 15.0
"""How long a refused value stays in its box after the last key (s) before the box shows
what runs again (the notification has said why meanwhile)."""
SETTLE_MAX = 8.0
"""The longest commit pause (s), whatever the pace."""
PACE_FACTOR = 1.6
"""The commit pause as a multiple of the longest gap between the number's keys."""
GAP_MAX = 6.0
"""A gap between two keys of one box longer than this (s) starts a new number."""


def typed_text(value: Any) -> str:
    """A number as the person typed it (``3.0`` -> '3', ``0.5`` -> '0.5')."""
    if isinstance(value, float):
        return f"{value:.12g}"
    return str(value)


class TypedInput:
    """The commit rule for typed numbers (see the module); thread safe.

    Attributes:
        settle_seconds, refuse_seconds, restore_seconds: the shortest pauses (s), see
            ``SETTLE_SECONDS``, ``REFUSE_SECONDS``, ``RESTORE_SECONDS``; settle 0 applies
            every client value at once.
    """

    def __init__(self) -> None:
        self.settle_seconds = SETTLE_SECONDS
        self.refuse_seconds = REFUSE_SECONDS
        self.restore_seconds = RESTORE_SECONDS
        self._lock = threading.Lock()
        self._pending: dict[int, int] = {}
        self._keys: dict[tuple[Any, str], tuple[float, float, int]] = {}
        """(client, box uuid) -> (last key time, longest gap, gaps) of the number typed."""

    def watch(self, server: Any) -> None:
        """See every GUI value message of ``server``'s clients, repeats included (viser
        calls its callbacks only on a change). Uses viser's message handler registry
        (``_websock_server.register_handler``, viser 1.1.1); without it the pause is
        measured from the last change."""
        try:
            from viser._messages import GuiUpdateMessage

            server._websock_server.register_handler(GuiUpdateMessage, self._on_message)
        except Exception:  # noqa: BLE001  another viser: fall back to update timestamps
            log.warning("cannot see key messages; typed values settle on value changes")

    def _on_message(self, client_id: Any, msg: Any) -> None:
        if "value" in getattr(msg, "updates", {}):
            self.key(client_id, str(msg.uuid))

    def key(self, client_id: Any, uuid: str, now: float | None = None) -> None:
        """A key message of box ``uuid`` from a client arrived (at ``now``, time.time())."""
        now = time.time() if now is None else now
        with self._lock:
            last, longest, n = self._keys.get((client_id, uuid), (0.0, 0.0, -1))
            gap = now - last
            if n < 0 or gap > GAP_MAX:  # the first key of a number
                self._keys[(client_id, uuid)] = (now, 0.0, 0)
            else:
                self._keys[(client_id, uuid)] = (now, max(longest, gap), n + 1)
            if len(self._keys) > 4096:  # clients that left: forget their old numbers
                self._keys = {k: v for k, v in self._keys.items() if now - v[0] < GAP_MAX}

    def pauses(self, client_id: Any, target: Any) -> tuple[float, float, float, float]:
        """(last key time, settle, refuse, restore pauses (s)) of the number in ``target``."""
        uuid = str(getattr(getattr(target, "_impl", None), "uuid", ""))
        with self._lock:
            last, longest, n = self._keys.get((client_id, uuid), (0.0, 0.0, 0))
        last = max(last, float(getattr(target, "update_timestamp", 0.0)))
        settle = max(self.settle_seconds, PACE_FACTOR * longest)
        if n < SHORT_KEYS:
            first = DECIMAL_PAUSE if _maybe_decimal(target) else FIRST_PAUSE
            settle = max(settle, first, self.settle_seconds)
        settle = min(settle, max(SETTLE_MAX, self.settle_seconds))
        refuse = max(self.refuse_seconds, settle + 2.0)
        return last, settle, refuse, max(self.restore_seconds, refuse + 4.0)

    def hold(self, event: Any, attempt: Callable[[Any, bool], bool],
             restore: Callable[[], None]) -> bool:
        """Hold a client's number until its pause, then ``attempt(event, final)`` it.

        An attempt that returns False (refused, nothing changed) is tried again with
        ``final`` True after the refuse pause (it notifies then); the box keeps the value
        until the restore pause has passed without a key, then ``restore()`` puts it back.
        A newer value of the same box cancels the older one's wait. Returns False if
        ``event`` is not a client's number (the caller applies it now).
        """
        target = getattr(event, "target", None)
        value = getattr(target, "value", None)
        client = getattr(event, "client", None)
        if (self.settle_seconds <= 0 or client is None or isinstance(value, bool)
                or not isinstance(value, (int, float))):
            return False
        cid = getattr(client, "client_id", None)
        key = id(target)
        with self._lock:
            gen = self._pending.get(key, 0) + 1
            self._pending[key] = gen
        refused = False

        def check() -> None:
            nonlocal refused
            if not self._current(key, gen):
                return  # a newer value of this box has its own timer
            last, settle, refuse, restore_after = self.pauses(cid, target)
            age = time.time() - last
            if age < settle - 1e-3:
                _timer(settle - age, check)
            elif refused:
                if age < restore_after - 1e-3:
                    _timer(restore_after - age, check)
                elif self._done(key, gen, cid, target):
                    restore()
            elif attempt(event, age >= refuse - 1e-3):
                self._done(key, gen, cid, target)
            else:
                refused = age >= refuse - 1e-3
                _timer((restore_after if refused else refuse) - age, check)

        _timer(self.settle_seconds, check)
        return True

    def _current(self, key: int, gen: int) -> bool:
        with self._lock:
            return self._pending.get(key) == gen

    def _done(self, key: int, gen: int, client_id: Any, target: Any) -> bool:
        """The held value is taken (or put back): the box's next key starts a new number
        (the gap before it is no typing pace)."""
        with self._lock:
            if self._pending.get(key) != gen:
                return False
            del self._pending[key]
            uuid = str(getattr(getattr(target, "_impl", None), "uuid", ""))
            self._keys.pop((client_id, uuid), None)
            return True

    def pending(self, handle: Any = None) -> bool:
        """Whether a typed value (of ``handle``, or of any box) is held: showing the state
        in that box would overwrite what is being typed."""
        with self._lock:
            return id(handle) in self._pending if handle is not None else bool(self._pending)


def _maybe_decimal(target: Any) -> bool:
    """Whether the box holds a whole number but takes decimals (a '.' may be on its way)."""
    try:
        v, step = float(target.value), getattr(target, "step", None)
        return v == int(v) and step is not None and float(step) % 1.0 != 0.0
    except (TypeError, ValueError, OverflowError):
        return False


def _timer(seconds: float, fn: Callable[[], None]) -> None:
    t = threading.Timer(max(seconds, 0.0), fn)
    t.daemon = True
    t.start()


__all__ = ["DECIMAL_PAUSE", "FIRST_PAUSE", "REFUSE_SECONDS", "RESTORE_SECONDS",
           "SETTLE_SECONDS", "TypedInput", "typed_text"]
