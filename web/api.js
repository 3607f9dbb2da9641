// The REST client: every call goes through request(), which adds the bearer
// token, parses JSON and turns RFC 9457 problem+json answers into ApiError
// with a readable message. Speaks only the API in proto/ (openapi.yaml and
// schemas/); nothing here knows about the page.

const TOKEN_KEY = 'ltnav.token';

export class ApiError extends Error {
  constructor(status, problem, path) {
    const title = (problem && problem.title) || `HTTP ${status}`;
    let detail = (problem && problem.detail) || '';
    if (problem && Array.isArray(problem.errors) && problem.errors.length) {
      detail = problem.errors.map((e) => `${e.pointer || ''} ${e.detail || ''}`.trim()).join('; ');
    }
    super(detail ? `${title}: ${detail}` : title);
    this.status = status;
    this.problem = problem || null;
    this.path = path;
  }
  // The server has no such endpoint at all (a feature of another version),
  // as opposed to "no such route id".
  get missingEndpoint() {
    return this.status === 404 && !!this.problem &&
        typeof this.problem.detail === 'string' &&
        this.problem.detail.startsWith('no resource at');
  }
}

export function token() {
  try { return sessionStorage.getItem(TOKEN_KEY) || ''; } catch { return ''; }
}
export function setToken(value) {
  try {
    if (value) sessionStorage.setItem(TOKEN_KEY, value);
    else sessionStorage.removeItem(TOKEN_KEY);
  } catch { /* private mode: the token lives for this page only */ }
}

async function parseBody(response) {
  const type = response.headers.get('Content-Type') || '';
  if (response.status === 204) return null;
  if (type.includes('json')) {
    try { return await response.json(); } catch { return null; }
  }
  return await response.text();
}

// method, path, JSON body (or a Blob/ArrayBuffer sent as octet-stream);
// `headers` adds request headers (If-Match).
export async function request(method, path, body, {raw = false, headers: extra = {}} = {}) {
  const headers = {...extra};
  const t = token();
  if (t) headers.Authorization = `Bearer ${t}`;
  let payload;
  if (body instanceof Blob || body instanceof ArrayBuffer) {
    headers['Content-Type'] = 'application/octet-stream';
    payload = body;
  } else if (body !== undefined) {
    headers['Content-Type'] = 'application/json';
    payload = JSON.stringify(body);
  }
  let response;
  try {
    response = await fetch(path, {method, headers, body: payload, cache: 'no-store'});
  } catch (e) {
    throw new ApiError(0, {title: 'Cannot reach the robot', detail: e.message}, path);
  }
  if (raw && response.ok) return response;
  const data = await parseBody(response);
  if (!response.ok) {
    const problem = data && typeof data === 'object' ? data
        : {title: `HTTP ${response.status}`, detail: typeof data === 'string' ? data.slice(0, 200) : ''};
    throw new ApiError(response.status, problem, path);
  }
  return data;
}

export const get = (path) => request('GET', path);
export const post = (path, body, options) => request('POST', path, body === undefined ? {} : body, options);
export const patch = (path, body, options) => request('PATCH', path, body, options);
export const del = (path, options) => request('DELETE', path, undefined, options);

// If-Match for a route at `version`: the change is refused (412) when the
// route is no longer at that version (someone pruned or restored it).
export const ifMatch = (version) => ({headers: {'If-Match': `"${version}"`}});

// Every item of a paged list (routes, runs, operations): follows each page's
// `next` until there is none, and concatenates body[key]. At most
// `maxPages` pages (a loop in the links must not hang the page).
export async function getAll(path, key, {maxPages = 100} = {}) {
  let body = await get(path);
  const items = [...((body && body[key]) || [])];
  for (let pages = 1; body && body.next && pages < maxPages; pages++) {
    body = await get(body.next);
    items.push(...((body && body[key]) || []));
  }
  return {...body, [key]: items, next: null};
}

// One GET per feature group, at start: a group whose endpoint the server
// does not have shows "not available on this robot". These are the only
// requests of the page that may answer 404 (the browser tests know them).
export const FEATURE_PROBES = {
  auth: '/api/v1/auth',
  library: '/api/v1/workspaces',
  operations: '/api/v1/operations',
};

// skip: names not to ask for (known absent: features[name] = false).
export async function probeFeatures(skip = []) {
  const features = {};
  const answers = {};
  for (const name of skip) features[name] = false;
  await Promise.all(Object.entries(FEATURE_PROBES).filter(([name]) => !skip.includes(name)).map(async ([name, path]) => {
    try {
      answers[name] = await get(path);
      features[name] = true;
    } catch (e) {
      // 401 means it exists but wants a token.
      features[name] = !(e.missingEndpoint || e.status === 404 || e.status === 405);
      answers[name] = e;
    }
  }));
  return {features, answers};
}
