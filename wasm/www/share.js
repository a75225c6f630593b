// The source kept in the URL: `#s=` + base64url(deflate-raw(UTF-8)), so a link reproduces
// the spec exactly. CompressionStream is in every current browser.
function toBase64Url(bytes) {
  let bin = '';
  for (let i = 0; i < bytes.length; i += 0x8000) bin += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  return btoa(bin).replace(/\+/g, '-').replace(/\//g, '_').replace(/=+$/, '');
}

function fromBase64Url(text) {
  const b64 = text.replace(/-/g, '+').replace(/_/g, '/');
  const bin = atob(b64 + '='.repeat((4 - (b64.length % 4)) % 4));
  return Uint8Array.from(bin, (c) => c.charCodeAt(0));
}

async function pipe(bytes, stream) {
  const out = new Blob([bytes]).stream().pipeThrough(stream);
  return new Uint8Array(await new Response(out).arrayBuffer());
}

export async function encodeSource(source) {
  const packed = await pipe(new TextEncoder().encode(source), new CompressionStream('deflate-raw'));
  return toBase64Url(packed);
}

export async function decodeSource(encoded) {
  const bytes = await pipe(fromBase64Url(encoded), new DecompressionStream('deflate-raw'));
  return new TextDecoder('utf-8', { fatal: true }).decode(bytes);
}

/** The source in the current URL's hash, or null. */
export async function sourceFromLocation() {
  const m = /(?:^#|&)s=([A-Za-z0-9_-]+)/.exec(location.hash);
  if (!m) return null;
  try { return await decodeSource(m[1]); } catch { return null; }
}

export async function writeLocation(source) {
  const url = `${location.pathname}${location.search}#s=${await encodeSource(source)}`;
  history.replaceState(null, '', url);
  return location.href;
}
