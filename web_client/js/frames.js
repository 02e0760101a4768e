// Frame scheduling for one session: a frame and the scene change it shows travel together (POST
// .../frame with the patch: one round trip), with up to two requests in flight, so the server
// renders the next view while the last one travels (its latest-wins queue drops what is
// overtaken); a still frame follows once the pointer rests. Changes that ask for no frame go as
// PATCHes, one at a time. A section the server refuses is put back to the last accepted value and
// the rest of the change still goes through. Depends on: api.js.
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
    // null | 'motion' | 'still' | 'refined' (the still after its fast frame) | 'patch' (send, no
    // frame): what is next
    this.want = null;
    this.patching = false; // a PATCH (a change sent without a frame) is in flight
    this.seq = 0;          // the number of the last patch sent (X-Ivie-Seq)
    this.sectionSeq = {};  // the number of the newest answered patch that set each section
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
    const frame = this.want !== 'patch';
    if (frame && this.inFlight >= MAX_IN_FLIGHT) return;
    const patch = this.dirty;
    const motion = this.want === 'motion';
    // A still is asked for progressively; the refined one after its fast frame is not.
    const progressive = this.want === 'still';
    this.dirty = {};
    this.want = null;
    if (frame) {
      this.fetchFrame(motion, patch, progressive);
    } else if (Object.keys(patch).length) {
      await this.sendPatch(patch);
    }
    this.pump();
  }

  // A change that asks for no frame: PATCH, the next request waiting for its answer.
  async sendPatch(patch) {
    this.patching = true;
    const seq = ++this.seq;
    try {
      await api.patchSession(this.sessionId, patch, seq);
      this.acceptPatch(patch, seq);
    } catch (err) {
      if (!this.refused(patch, err, 'patch', false)) this.onError(err);
    }
    this.patching = false;
  }

  // Records the sections of a patch the server applied, except those a newer patch set and
  // that were answered first (the server skipped them too: X-Ivie-Seq).
  acceptPatch(patch, seq) {
    const fresh = {};
    for (const [section, value] of Object.entries(patch)) {
      if ((this.sectionSeq[section] ?? 0) > seq) continue;
      this.sectionSeq[section] = seq;
      fresh[section] = value;
    }
    Object.assign(this.accepted, structuredClone(fresh));
    this.onPatched(fresh);
  }

  // A patch is all or nothing: when the server refused one section, that section goes back to
  // its last accepted value and the other sections are sent again (unless newer values of them
  // are waiting), with the frame that was asked for (`want`); `resend`: the server may hold the
  // refused value. Returns false for an error that is not such a refusal.
  refused(patch, err, want, resend) {
    const section = sectionOf(err.field);
    if (!(err.status >= 400 && err.status < 500 && section in patch)) return false;
    if (!this.reject(section, err, this.accepted, resend)) return false;
    delete patch[section];
    this.dirty = { ...patch, ...this.dirty };
    if (!this.want) this.want = want;
    return true;
  }

  // One frame request: the patch (possibly empty) and the frame of the patched scene.
  async fetchFrame(motion, patch, progressive = false) {
    this.inFlight++;
    const hasPatch = Object.keys(patch).length > 0;
    const seq = hasPatch ? ++this.seq : this.seq;
    const sent = { ...structuredClone(this.accepted), ...structuredClone(patch) };
    try {
      const f = hasPatch
        ? await api.patchedFrame(this.sessionId, patch, { motion, progressive, seq })
        : await api.frame(this.sessionId, { motion, progressive });
      if (hasPatch) this.acceptPatch(patch, seq);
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
        // The fast frame of a still: the refined one next, unless the view moved on meanwhile
        // (its newer frame comes instead). The server draws it once: the request joins it.
        if (f.refining && !this.want) this.want = 'refined';
      }
    } catch (err) {
      // A refused patch; else a scene the server accepted but cannot render (a method this
      // machine lacks): back to what rendered last, so that later frames are not refused too.
      const section = sectionOf(err.field);
      const changed = section in sent && JSON.stringify(sent[section]) !== JSON.stringify(this.rendered[section]);
      // A frame's patch is checked whole before it is applied (400: nothing applied); a 4xx of
      // the render (422: a method that cannot draw it) comes after it was.
      if (hasPatch && this.refused(patch, err, motion ? 'motion' : 'still', err.status !== 400)) {
        // the rest is sent again by pump()
      } else if (hasPatch && !(err.status >= 400 && err.status < 500)) {
        // A server or network failure: whether the patch was applied is unknown, so it goes
        // again with the next request (numbered anew; unless newer values are waiting).
        this.dirty = { ...patch, ...this.dirty };
        this.onError(err);
      } else if (err.status >= 400 && err.status < 500 && changed && this.reject(section, err, this.rendered, true)) {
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
