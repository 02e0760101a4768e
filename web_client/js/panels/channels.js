// The Channels panel and the Volume panel's channel choice: the colour composite or one channel.
// Depends on: state.js, api.js, channels.js, errors.js, scene.js.
import * as api from '../api.js';
import { ChannelsPanel, windowMap } from '../channels.js';
import { clearField, showMessage } from '../errors.js';
import { clone } from '../scene.js';
import { $, app, change, channelCount, composite, dataRange, syncControls, volumeEntry } from '../state.js';

// The values a stored integer sample can take, for a volume of that type (float: unknown).
const STORED = { uint8: { min: 0, max: 255, bits: 8 }, uint16: { min: 0, max: 65535, bits: 16 } };

const channelsPanel = new ChannelsPanel($('channel-list'), {
  onChange: (channels) => change({ channels: clone(channels) }),
  onError: (field, message) => showMessage(field, message, '', { local: true }),
  onClear: clearField,
  // A channel's own chain may move its values anywhere (window / level maps them onto [0, 1]).
  allowed: (c) => (c.chain?.length ? null : STORED[volumeEntry(app.scene.volume.path)?.type] || null),
});

// The composite's channels for a volume that shows one channel now: the ones shown before, else
// each channel in its listed colour over the data range.
function compositeChannels() {
  if (app.lastChannels && app.lastChannels.length === channelCount()) return clone(app.lastChannels);
  const colors = volumeEntry(app.scene.volume.path)?.channel_colors || [];
  const [lo, hi] = dataRange();
  return Array.from({ length: channelCount() }, (_, i) => ({
    channel: i, visible: true, colormap: windowMap({ color: colors[i] || [1, 1, 1], lo, hi, opacity: 0.3 }) }));
}

// Switches between the composite ('all') and one channel alone with the transfer-function editor.
function selectChannel(which) {
  if (which === 'all') {
    change({ channels: compositeChannels() });
  } else {
    if (composite()) app.lastChannels = clone(app.scene.channels);
    app.pendingAutoContrast = true;
    change({ channels: [], volume: { ...app.scene.volume, channel: Number(which) }, transfer: app.scene.transfer }, { frame: false });
  }
  syncControls();
}

// Takes the channels the server chose (a new session or volume) into the scene and the panel.
export async function adoptServerChannels() {
  app.serverChannels = false;
  const held = await api.getSession(app.sessionId);
  app.scene.channels = held.channels || [];
  app.scheduler.accepted.channels = clone(app.scene.channels);
  app.scheduler.rendered.channels = clone(app.scene.channels);
  // The previous volume's chain, unused under the channels, must not come back with a channel
  // shown alone: the server drops it too.
  if (held.transfer?.chain?.length) change({ transfer: app.scene.transfer }, { frame: false });
  syncControls();
}

export function wire() {
  $('channel-select').addEventListener('change', () => selectChannel($('channel-select').value));
}

export function sync() {
  const s = app.scene;
  const v = volumeEntry(s.volume.path);
  const channels = (v && v.channels) || 1;
  const all = channels > 1 ? [new Option('all (colour composite)', 'all')] : [];
  $('channel-select').replaceChildren(...all, ...Array.from({ length: channels }, (_, i) => new Option(`channel ${i}`, String(i))));
  $('channel-select').value = composite() ? 'all' : String(s.volume.channel ?? 0);
  $('channels-panel').hidden = !composite();
  $('tf-panel').hidden = $('chain-panel').hidden = composite();
  channelsPanel.set(s.channels);
}
