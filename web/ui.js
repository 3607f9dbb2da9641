// Messages, the one modal dialog and the token prompt; `act` runs a control's
// action and turns its error into a message.

import {ApiError, setToken, token} from './api.js';
import {$} from './state.js';
import {restartStream} from './live.js';

// ---------- messages ----------

export function message(text, kind = 'error', timeoutMs = 9000) {
  const box = $('messages');
  const item = document.createElement('div');
  item.className = `message ${kind}`;
  item.setAttribute('role', kind === 'error' ? 'alert' : 'status');
  const span = document.createElement('span');
  span.textContent = text;
  const close = document.createElement('button');
  close.type = 'button'; close.className = 'small'; close.textContent = 'Dismiss';
  close.setAttribute('aria-label', 'Dismiss message');
  close.addEventListener('click', () => item.remove());
  item.append(span, close);
  box.append(item);
  while (box.children.length > 4) box.firstChild.remove();
  if (timeoutMs) setTimeout(() => item.remove(), timeoutMs);
}

export function reportError(e, what) {
  if (e instanceof ApiError && e.status === 401) askToken('The robot wants a token for that.');
  message(`${what}: ${e.message}`, 'error');
}

// Runs an action from a control; errors become messages.
export async function act(what, fn) {
  try { return await fn(); } catch (e) { reportError(e, what); return undefined; }
}

// ---------- the dialog ----------

export function ask(title, text, {input = null, ok = 'OK', value = '', secret = false} = {}) {
  const dialog = $('ask');
  $('ask-title').textContent = title;
  $('ask-text').textContent = text;
  $('ask-ok').textContent = ok;
  const field = $('ask-input');
  field.hidden = $('ask-label').hidden = !input;
  if (input) { $('ask-label').textContent = input; field.value = value; field.type = secret ? 'password' : 'text'; }
  dialog.returnValue = '';
  dialog.showModal();
  if (input) field.focus(); else $('ask-ok').focus();
  return new Promise((resolve) => {
    dialog.addEventListener('close', () => {
      resolve(dialog.returnValue === 'ok' ? (input ? field.value.trim() : true) : null);
    }, {once: true});
  });
}

export async function askToken(reason) {
  if ($('ask').open) return;
  const value = await ask('Token', `${reason} Enter the robot's API token (kept for this browser tab only).`,
                          {input: 'Token', ok: 'Use token', value: token(), secret: true});
  if (value === null) return;
  setToken(value);
  restartStream();
  message('token saved for this tab', 'info', 3000);
}
