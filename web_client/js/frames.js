// Frame scheduling for one session: scene changes are sent as PATCHes (one at a time, in order),
// then frames are fetched with up to two requests in flight, so the server renders the next
// view while the last one travels (its latest-wins queue drops what is overtaken); a still frame
// follows once the pointer rests. A section the server refuses is put back to the last accepted
// value and the rest of the change still goes through. Depends on: api.js.
import * as api from './api.js';

// Two: one frame rendering on the server and one waiting there; a third would only replace the
// waiting one (docs/api.md "Latest wins") and cost a round trip.
export const MAX_IN_FLIGHT = 2;

// The top-level scene section a field belongs to ("camera.fov_y_deg" -> "camera").
export const sectionOf = (field) => String(field || '').split(/[.[]/)[0];

export class FrameScheduler {
  // accepted: the scene the session was created with. onFrame(frameInfo, motion) shows a frame;
  // onError(err) reports a failed request; onRejected(section, value, err) after the server
  // refused a section (value: the last accepted one, now in force again); onPatched(patch) after
  // the server accepted a patch; restMs is the pause before a still frame.
  constructor({ sessionId, accepted, onFrame, onError, onRejected = () => {}, onPatched = () => {}, restMs = 150 }) {
    this.sessionId = sessionId;
    this.accepted = structuredClone(accepted || {});
    this.rendered = structuredClone(this.accepted); // the sections of the last frame that rendered
    this.onFrame = onFrame;
    this.onError = onError;
    this.onRejected = onRejected;
    this.onPatched = onPatched;
    this.restMs = restMs;
    this.dirty = {};       // scene sections changed since the last PATCH (newest value of each)
    this.want = null;      // null | 'motion' | 'still' | 'patch' (send, no frame): what is next
    this.patching = false; // a PATCH is in flight
    this.inFlight = 0;     // frame requests in flight
    this.restTimer = 0;
    this.resting = false;  // a still frame is due once the motion rests
    this.shownVersion = -Infinity;
    this.shownMotion = true;
    this.idleWaiters = [];
  }

  // Records changed sections; a motion change asks for a motion frame now and a still one once
  // changes stop for restMs, any other change asks for a still frame, unless `frame` is false:
  // then the sections are only sent (the page asks for the frame once it has adjusted more).
  change(sections, { motion = false, frame = true } = {}) {
    Object.assign(this.dirty, structuredClone(sections));
    clearTimeout(this.restTimer);
    if (motion) {
      this.want = 'motion';
      this.resting = true;
      this.restTimer = setTimeout(() => this.still(), this.restMs);
    } else if (frame) {
      this.want = 'still';
    } else if (!this.want) {
      this.want = 'patch';
    }
    this.pump();
  }

  // Asks for a still frame of the current scene.
  still() {
    clearTimeout(this.restTimer);
    this.resting = false;
    this.want = 'still';
    this.pump();
  }

  // Resolves when nothing is pending or in flight, the still frame after motion included (for
  // movie making and tests).
  idle() {
    if (this.quiet()) return Promise.resolve();
    return new Promise((resolve) => this.idleWaiters.push(resolve));
  }

  quiet() {
    return !this.patching && !this.inFlight && !this.want && !this.resting;
  }

  // Puts a refused section back to its last good value (on the server too, when it already holds
  // the refused one) and tells the page.
  reject(section, err, good, resend) {
    if (!(section in good)) return false;
    this.accepted[section] = structuredClone(good[section]);
    if (resend && !(section in this.dirty)) this.dirty[section] = structuredClone(good[section]);
    this.onRejected(section, structuredClone(good[section]), err);
    return true;
  }

  async pump() {
    if (this.patching) return;
    if (!this.want) {
      if (this.quiet()) for (const w of this.idleWaiters.splice(0)) w();
      return;
    }
    if (this.inFlight >= MAX_IN_FLIGHT) return;
    const patch = this.dirty;
    const motion = this.want === 'motion';
    const frame = this.want !== 'patch';
    this.dirty = {};
    this.want = null;
    if (Object.keys(patch).length) {
      this.patching = true;
      try {
        await api.patchSession(this.sessionId, patch);
        Object.assign(this.accepted, structuredClone(patch));
        this.onPatched(patch);
      } catch (err) {
        const section = sectionOf(err.field);
        if (err.status >= 400 && err.status < 500 && section in patch && this.reject(section, err, this.accepted, false)) {
          // A PATCH is all or nothing: send the other sections again (unless newer values of
          // them are already waiting), and the frame that was asked for.
          delete patch[section];
          this.dirty = { ...patch, ...this.dirty };
          if (!this.want) this.want = frame ? (motion ? 'motion' : 'still') : 'patch';
        } else {
          this.onError(err);
        }
        this.patching = false;
        this.pump();
        return;
      }
      this.patching = false;
    }
    if (frame) this.fetchFrame(motion);
    this.pump();
  }

  async fetchFrame(motion) {
    this.inFlight++;
    const sent = structuredClone(this.accepted);
    try {
      const f = await api.frame(this.sessionId, { motion });
      // The server may answer a waiting motion request with the newer still frame (latest wins).
      const drawn = f.motion ?? motion;
      // An answer older than the frame on screen is stale (the server may finish out of order),
      // and so is a motion frame of the scene whose still frame is already shown.
      const stale = f.sceneVersion < this.shownVersion || (f.sceneVersion === this.shownVersion && drawn && !this.shownMotion);
      if (!stale) {
        if (Number.isFinite(f.sceneVersion)) this.shownVersion = f.sceneVersion;
        this.shownMotion = drawn;
        this.rendered = sent;
        this.onFrame(f, drawn);
      }
    } catch (err) {
      // A scene the server accepted but cannot render (a method this machine lacks): back to
      // what rendered last, so that later frames are not refused too.
      const section = sectionOf(err.field);
      const changed = section in sent && JSON.stringify(sent[section]) !== JSON.stringify(this.rendered[section]);
      if (err.status >= 400 && err.status < 500 && changed && this.reject(section, err, this.rendered, true)) {
        if (!this.want) this.want = 'still';
      } else {
        this.onError(err);
      }
    } finally {
      this.inFlight--;
      this.pump();
    }
  }
}
