// The web client's entry point: wires the viewer and the panels to the shared scene (state.js) and
// opens the session. Depends on: auth.js, state.js, session.js, panels/ (one module per panel).
import { watchAccess } from './auth.js';
import * as boundaries from './panels/boundaries.js';
import * as channels from './panels/channels.js';
import * as clip from './panels/clip.js';
import * as render from './panels/render.js';
import * as snapshot from './panels/snapshot.js';
import { slices } from './panels/slices.js';
import * as topbar from './panels/topbar.js';
import * as transfer from './panels/transfer.js';
import * as view from './panels/view.js';
import * as volume from './panels/volume.js';
import { start } from './session.js';
import { app, onSync } from './state.js';

// syncControls() puts the panels in step with the scene in this order (the Channels panel shows or
// hides the transfer editor before it draws).
onSync(volume.sync, channels.sync, render.sync, clip.sync, transfer.sync);

// The parts the browser tests reach through window.ivie.
app.viewer = view.viewer;
app.slices = slices;
app.tf = transfer.tf;
app.chain = transfer.chain;

watchAccess();
for (const panel of [volume, channels, render, clip, transfer, boundaries, snapshot, topbar, view]) panel.wire();
start();
