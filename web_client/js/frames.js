// Frame scheduling for one session: scene changes are sent as PATCHes, then a frame is fetched,
// with at most one request in flight (latest wins) and a still frame once the pointer rests.
// Depends on: api.js.
import * as api from './api.js';

export class FrameScheduler {
  // onFrame(frameInfo, motion) shows a frame; onError(err, patch) reports a failed request;
  // onPatched(patch) runs after the server accepted a patch; restMs is the pause before a still.
  constructor({ sessionId, onFrame, onError, onPatched = () => {}, restMs = 150 }) {
    this.sessionId = sessionId;
    this.onFrame = onFrame;
    this.onError = onError;
    this.onPatched = onPatched;
    this.restMs = restMs;
    this.dirty = {};       // scene sections changed since the last PATCH (newest value of each)
    this.want = null;      // null | 'motion' | 'still': the next frame to ask for
    this.busy = false;     // a PATCH or frame request is in flight
    this.restTimer = 0;
    this.shownVersion = -Infinity;
    this.idleWaiters = [];
  }

  // Records changed sections; a motion change asks for a motion frame now and a still one once
  // changes stop for restMs, any other change asks for a still frame.
  change(sections, { motion = false } = {}) {
    Object.assign(this.dirty, sections);
    clearTimeout(this.restTimer);
    if (motion) {
      this.want = 'motion';
      this.restTimer = setTimeout(() => this.still(), this.restMs);
    } else {
      this.want = 'still';
    }
    this.pump();
  }

  // Asks for a still frame of the current scene.
  still() {
    clearTimeout(this.restTimer);
    this.want = 'still';
    this.pump();
  }

  // Resolves when nothing is pending or in flight (for movie making and tests).
  idle() {
    if (!this.busy && !this.want) return Promise.resolve();
    return new Promise((resolve) => this.idleWaiters.push(resolve));
  }

  async pump() {
    if (this.busy) return;
    if (!this.want) {
      for (const w of this.idleWaiters.splice(0)) w();
      return;
    }
    const patch = this.dirty;
    const motion = this.want === 'motion';
    this.dirty = {};
    this.want = null;
    this.busy = true;
    try {
      if (Object.keys(patch).length) {
        await api.patchSession(this.sessionId, patch);
        this.onPatched(patch);
      }
      const f = await api.frame(this.sessionId, { motion });
      // An answer older than the frame on screen is stale (the server may finish out of order).
      if (!(f.sceneVersion < this.shownVersion)) {
        if (Number.isFinite(f.sceneVersion)) this.shownVersion = f.sceneVersion;
        this.onFrame(f, motion);
      }
    } catch (err) {
      this.onError(err, patch);
    } finally {
      this.busy = false;
      this.pump();
    }
  }
}
