// Access to a server that needs a token (docs/security.md): a 401 from any call, or a link whose
// token was refused (/#token-rejected), shows a page asking for the token; its form opens
// /?token=..., which the server exchanges for a session cookie. Depends on: the page's document.

// The answer to a refused credential: shows the token page (once), with the first reason given
// (a refused link's reason is not replaced by the 401s of the calls that follow).
export function unauthorized(message = '') {
  if (typeof document === 'undefined') return;
  const page = tokenPage();
  if (!page.hidden) return;
  page.querySelector('#token-reason').textContent = message;
  page.hidden = false;
  page.querySelector('#token-input').focus();
}

// Watches for refused credentials: a link whose token the server refused, and 401 answers
// (api.js and upload.js dispatch "ivie:unauthorized").
export function watchAccess() {
  window.addEventListener('ivie:unauthorized', (e) =>
    unauthorized(e.detail?.field === 'Cookie'
      ? 'Your browser\'s session with this server has expired (or the server restarted). Enter the token again.'
      : 'This IVIE server needs a token. Enter it, or open the link printed when the server started.'));
  if (location.hash === '#token-rejected') {
    history.replaceState(null, '', location.pathname);
    unauthorized('That token was not accepted by this server. Check it, or ask for a new link.');
  }
}

function tokenPage() {
  let page = document.getElementById('token-page');
  if (page) return page;
  page = document.createElement('div');
  page.id = 'token-page';
  page.className = 'token-page';
  page.hidden = true;
  page.setAttribute('role', 'dialog');
  page.setAttribute('aria-modal', 'true');
  page.setAttribute('aria-labelledby', 'token-title');
  page.innerHTML = `
    <form id="token-form" class="token-form">
      <h2 id="token-title">This server needs a token</h2>
      <p id="token-reason"></p>
      <label>Token <input id="token-input" name="token" type="password" autocomplete="off" spellcheck="false" required></label>
      <button id="token-open" type="submit">Open</button>
      <p class="muted small">The server prints a link with its token when it starts
        (<code>http://…/?token=…</code>); ask whoever runs it. The token is swapped for a
        cookie at once and leaves the address bar.</p>
    </form>`;
  page.querySelector('form').addEventListener('submit', (e) => {
    e.preventDefault();
    const token = page.querySelector('#token-input').value.trim();
    if (!token) return;
    // A scene link (#scene=...) survives the server's redirect.
    const scene = location.hash.startsWith('#scene=') ? location.hash : '';
    location.assign(`/?token=${encodeURIComponent(token)}${scene}`);
  });
  document.body.append(page);
  return page;
}
