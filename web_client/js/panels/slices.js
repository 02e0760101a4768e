// The slice views beside the 3-D view, wired to the session's /slice endpoint.
// Depends on: state.js, api.js, errors.js, slices.js.
import * as api from '../api.js';
import { showError } from '../errors.js';
import { SliceViews } from '../slices.js';
import { $, app } from '../state.js';

export const slices = new SliceViews($('slice-views'), {
  fetchSlice: async (axis, index, width) => (await api.slice(app.sessionId, axis, index, width)).blob(),
  onError: (err) => showError(err),
});

let sliceTimer = 0;
// The slice views follow what they show (volume, colour maps, chains), not the camera; asked
// once edits rest, after the still frame, so they never delay the 3-D view.
export function refreshSlicesSoon() {
  clearTimeout(sliceTimer);
  const s = app.scheduler.accepted;
  const key = JSON.stringify([s.volume, s.channels, s.transfer]);
  sliceTimer = setTimeout(() => (app.work = Promise.all([app.work, slices.refresh(key)])), 100);
}
