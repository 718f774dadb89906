/* puu2r-viz input reporter: tells the server what viser 1.1.1's client does not.
 *
 * viser's slider sends its track and its number box through one setValue, and no number
 * input reports Enter or leaving the box. This script watches the page's own events and,
 * through viser's websocket worker, sends small reports to a channel uuid that no GUI
 * element has (viser's own handler ignores them; the app's message handler reads them):
 *   "v UUID box|track|left|?"  just before each value message of control UUID: where it
 *                        came from ("left": sent after the person left the box, not what
 *                        it showed then: viser's clamp on blur)
 *   "k UUID"             a key edited UUID's box (also '.', which sends no value)
 *   "c UUID TEXT"        Enter or leaving the box: TEXT is what the box shows; commit it
 *   "l UUID"             the box was left without a number in it
 *   "s UUID TEXT PAUSE"  no key in UUID's box for PAUSE s after TEXT: the typing pause
 *                        ended (timed here, where the keys happen, not where they arrive)
 *   "i WxH FX FY"        a click on a GUI image of natural size W x H pixels, at the
 *                        fractions FX, FY of its width and height (from its top left)
 *   "m WxH FX FY" / "m"  the pointer moved over a GUI image (same fields as "i"; at most
 *                        one report every HOVER s) / left it
 *   "h"                  this page runs the reporter (sent once its websocket is known)
 *   "r"                  this page has drawn its scene (two frames after the panel)
 * Keys are timed by their events' timeStamp (when they happened, not when a busy page
 * got to them). The pause: SETTLE s after a box's last key, or PACE_FACTOR times this
 * page's key gap (the median of its last PACE_KEYS gaps, or this number's longest) when
 * that is longer, at most SETTLE_MAX; a timer that fires LATE s late (the page was starved) waits RECHECK s
 * more, up to RECHECKS times, so that a key queued meanwhile is seen first.
 * It runs once per page (the GUI may mount it again).
 */
(function () {
  if (window.__puu2rInput) return;
  var state = (window.__puu2rInput = { installed: performance.now(), ready: null });
  var CH = "__CHANNEL__";
  var proto = Worker.prototype;
  var post = proto.postMessage;
  var worker = null;
  var source = {}; /* uuid -> "box" | "track" | "left": the last action on that control */
  var leftText = {}; /* uuid -> what its box showed when the person left it */
  var sent = {}; /* uuid -> the last value sent */
  var sentAt = {}; /* uuid -> performance.now() when it went out */
  var keyAt = {}; /* uuid -> performance.now() when its box's last key was handled */
  var waiting = {}; /* uuid -> a report ("c" or "s" with its text) waiting for its value */
  var boxes = {}; /* uuid -> its number box element */
  var timers = {}; /* uuid -> the typing pause's timer */
  var lastKey = {}; /* uuid -> performance.now() of its last key */
  var longest = {}; /* uuid -> the longest key gap (ms) of the number being typed */
  var gaps = []; /* this page's last key gaps (ms) */
  var SETTLE = __SETTLE__ * 1000, PACE = __PACE_FACTOR__, MAX = __SETTLE_MAX__ * 1000;
  var GAP_MAX = __GAP_MAX__ * 1000, KEYS = __PACE_KEYS__;
  var LATE = __LATE__ * 1000, RECHECK = __RECHECK__ * 1000, RECHECKS = __RECHECKS__;
  var HOVER_MS = __HOVER__ * 1000;

  function raw(w, text) {
    post.call(w, { type: "send", message: {
      type: "GuiUpdateMessage", uuid: CH, updates: { value: text } } });
  }
  function say(text) {
    if (worker) raw(worker, text);
  }
  function whenOut(u, kind, text) {
    /* report kind+text once the box's value has gone out (viser throttles it 50 ms): a
     * value sent after the box's last key is that key's (viser may have rounded it) */
    var x = Number(text);
    if (sent[u] === x || sent[u] === undefined || outSinceKey(u)) {
      say(kind + " " + u + " " + text);
      return;
    }
    var mine = { kind: kind, text: text };
    waiting[u] = mine;
    setTimeout(function () {
      if (waiting[u] === mine) {
        delete waiting[u];
        say(kind + " " + u + " " + text);
      }
    }, 400);
  }
  function outSinceKey(u) {
    return sentAt[u] !== undefined && sentAt[u] >= (keyAt[u] || 0);
  }
  function median(xs) {
    var s = xs.slice().sort(function (a, b) { return a - b; });
    var n = s.length;
    return n === 0 ? 0 : n % 2 ? s[(n - 1) / 2] : (s[n / 2 - 1] + s[n / 2]) / 2;
  }
  function pauseOf(u) {
    return Math.min(Math.max(SETTLE, PACE * Math.max(median(gaps), longest[u] || 0)),
                    Math.max(MAX, SETTLE));
  }
  function stop(u) {
    if (timers[u]) clearTimeout(timers[u]);
    delete timers[u];
  }
  function arm(u) {
    /* (re)start u's typing pause from its last key's time stamp: its end is reported
     * unless a key or value comes first */
    stop(u);
    var wait = pauseOf(u);
    var due = (lastKey[u] === undefined ? performance.now() : lastKey[u]) + wait;
    var rechecks = 0;
    function fire() {
      var late = performance.now() - due;
      if (late > LATE && rechecks < RECHECKS) {
        rechecks += 1;
        due = performance.now() + RECHECK;
        timers[u] = setTimeout(fire, RECHECK);
        return;
      }
      delete timers[u];
      delete lastKey[u];
      var box = boxes[u];
      var text = box ? String(box.value).trim() : "";
      if (text !== "" && isFinite(Number(text)))
        whenOut(u, "s", text + " " + (wait / 1000));
    }
    timers[u] = setTimeout(fire, Math.max(0, due - performance.now()));
  }
  function keyed(u, stamp) {
    /* stamp: the key event's timeStamp, when the key happened (a starved page handles
     * its queued keys late, in a burst: their handling times would shrink the gaps) */
    keyAt[u] = performance.now();
    var now = Math.min(stamp, keyAt[u]);
    var last = lastKey[u];
    if (last === undefined || now - last > GAP_MAX) {
      longest[u] = 0;
    } else {
      gaps.push(now - last);
      if (gaps.length > KEYS) gaps.shift();
      longest[u] = Math.max(longest[u] || 0, now - last);
    }
    lastKey[u] = now;
    arm(u);
  }
  proto.postMessage = function (data) {
    var m = data && data.type === "send" ? data.message : null;
    if (!m) return post.apply(this, arguments);
    if (!worker) {
      worker = this;
      raw(this, "h");
    }
    worker = this;
    var u = m.uuid;
    if (m.type !== "GuiUpdateMessage" || u === CH || !m.updates || !("value" in m.updates))
      return post.apply(this, arguments);
    var src = source[u] || "?";
    /* a value sent after the box was left, other than what it showed, is viser's own
     * (it clamps an out-of-range number on blur): not the person's */
    if (src === "left" && Number(leftText[u]) === m.updates.value) src = "box";
    raw(this, "v " + u + " " + src);
    var out = post.apply(this, arguments);
    sent[u] = m.updates.value;
    sentAt[u] = performance.now();
    var w = waiting[u];
    if (w !== undefined && (Number(w.text.split(" ")[0]) === sent[u] || outSinceKey(u))) {
      raw(this, w.kind + " " + u + " " + w.text);
      delete waiting[u];
    }
    if (source[u] === "box" && boxes[u] && lastKey[u] !== undefined) arm(u);
    return out;
  };

  function uuidOf(el) {
    for (var e = el; e && e !== document.body; e = e.parentElement) {
      var l = e.querySelector ? e.querySelector("label[for]") : null;
      if (l) return l.htmlFor;
    }
    return null;
  }
  function commit(u, box) {
    stop(u);
    delete lastKey[u];
    var text = String(box.value).trim();
    if (text === "" || !isFinite(Number(text))) say("l " + u);
    else whenOut(u, "c", text);
  }
  function isBox(el) {
    return el && el.tagName === "INPUT" && el.type !== "hidden" && el.type !== "checkbox";
  }
  document.addEventListener("keydown", function (ev) {
    var t = ev.target;
    var u = uuidOf(t);
    if (!u) return;
    if (t.getAttribute && t.getAttribute("role") === "slider") {
      source[u] = "track"; /* arrow keys on the thumb: whole steps */
      return;
    }
    if (!isBox(t)) return;
    source[u] = "box";
    boxes[u] = t;
    if (ev.key === "Enter") commit(u, t);
    else if (ev.key.length === 1 || ev.key === "Backspace" || ev.key === "Delete") {
      say("k " + u);
      keyed(u, ev.timeStamp);
    }
  }, true);
  document.addEventListener("paste", function (ev) {
    var u = isBox(ev.target) ? uuidOf(ev.target) : null;
    if (u) {
      source[u] = "box";
      boxes[u] = ev.target;
      keyed(u, ev.timeStamp);
    }
  }, true);
  document.addEventListener("focusout", function (ev) {
    var t = ev.target;
    var u = isBox(t) ? uuidOf(t) : null;
    if (u && source[u] === "box") {
      commit(u, t);
      source[u] = "left";
      leftText[u] = String(t.value).trim();
    }
  }, true);
  document.addEventListener("pointerdown", function (ev) {
    var t = ev.target;
    var on = t && t.closest ? t.closest(
      ".mantine-Slider-root, [role=slider], .mantine-NumberInput-control") : null;
    var u = on ? uuidOf(on) : null;
    if (u) source[u] = "track";
  }, true);

  function imageAt(ev) {
    /* "WxH FX FY" of a pointer event on a GUI image (a blob: one), or null */
    var t = ev.target;
    if (!t || t.tagName !== "IMG" || !t.naturalWidth || !/^blob:/.test(t.src || "")) return null;
    var r = t.getBoundingClientRect();
    if (!(r.width > 0 && r.height > 0)) return null;
    return t.naturalWidth + "x" + t.naturalHeight + " "
        + ((ev.clientX - r.left) / r.width).toFixed(5) + " "
        + ((ev.clientY - r.top) / r.height).toFixed(5);
  }
  document.addEventListener("click", function (ev) {
    var at = imageAt(ev);
    if (at) say("i " + at);
  }, true);
  var hoverAt = null, hoverSent = 0, hoverTimer = null;
  function hoverSay() {
    hoverTimer = null;
    hoverSent = performance.now();
    say(hoverAt ? "m " + hoverAt : "m");
  }
  function hover(at) {
    /* the pointer over a GUI image: at most one report every HOVER_MS, the last one kept */
    if (at === hoverAt) return;
    hoverAt = at;
    if (hoverTimer) return;
    hoverTimer = setTimeout(hoverSay, Math.max(0, HOVER_MS - (performance.now() - hoverSent)));
  }
  document.addEventListener("mousemove", function (ev) {
    var at = imageAt(ev);
    if (at || hoverAt) hover(at);
  }, true);

  function ready() {
    if (!worker || !document.querySelector("canvas")) {
      setTimeout(ready, 50);
      return;
    }
    requestAnimationFrame(function () {
      requestAnimationFrame(function () {
        state.ready = performance.now();
        say("r");
      });
    });
  }
  ready();
})();
