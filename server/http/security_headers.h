#pragma once

// The response headers that tell a browser what the dashboard may do, sent
// on every HTTP answer of the server (pages, scripts, API bodies, problems)
// unless a handler set the same field itself. The policy fits the page as it
// is (web/README.md): same-origin ES modules and one stylesheet, no inline
// script or style, fetch and the stream WebSocket to the server that served
// the page, the camera panorama as a blob: image. Anything else a page of
// this origin tries (an injected inline script, a foreign script or beacon,
// being framed by another site) is refused by the browser.

namespace ltnav::server::http {

struct HeaderField {
  const char* name;
  const char* value;
};

// 'self' in connect-src covers ws:// and wss:// to the page's own host and
// port (CSP level 3), which is where web/stream.js connects.
inline constexpr char kContentSecurityPolicy[] =
    "default-src 'none'; script-src 'self'; style-src 'self'; "
    "img-src 'self' blob:; connect-src 'self'; base-uri 'none'; "
    "form-action 'self'; frame-ancestors 'none'";

inline constexpr HeaderField kSecurityHeaders[] = {
    {"Content-Security-Policy", kContentSecurityPolicy},
    // Scripts and styles run only when served with their own type.
    {"X-Content-Type-Options", "nosniff"},
    // No page of the robot's may be framed (frame-ancestors for browsers
    // without CSP level 2).
    {"X-Frame-Options", "DENY"},
    // Route names and ids in URLs do not leak to other sites.
    {"Referrer-Policy", "no-referrer"},
};

}  // namespace ltnav::server::http
