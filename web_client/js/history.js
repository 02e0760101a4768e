// Undo and redo of scene edits: a list of scene states (plain JSON), the current one marked; a
// new state after an undo drops the states that were undone. Depends on: nothing.

export class History {
  // limit: how many states are kept (the oldest go first).
  constructor(limit = 100) {
    this.limit = limit;
    this.states = [];
    this.at = -1;
  }

  // Records `state` as the newest one unless it equals the current state; true when recorded.
  record(state) {
    const text = JSON.stringify(state);
    if (this.at >= 0 && JSON.stringify(this.states[this.at]) === text) return false;
    this.states.splice(this.at + 1);
    this.states.push(JSON.parse(text));
    if (this.states.length > this.limit) this.states.shift();
    this.at = this.states.length - 1;
    return true;
  }

  canUndo() {
    return this.at > 0;
  }

  canRedo() {
    return this.at < this.states.length - 1;
  }

  // The state before the current one (a copy), or null at the start.
  undo() {
    if (!this.canUndo()) return null;
    this.at--;
    return structuredClone(this.states[this.at]);
  }

  // The state after the current one (a copy), or null at the end.
  redo() {
    if (!this.canRedo()) return null;
    this.at++;
    return structuredClone(this.states[this.at]);
  }
}
