/* view: the HTML page; the page's script recomputes composite.h's maths. */
#include "tools/view.h"

#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/fileio.h"
#include "base/json.h"

static const char page_style[] =
    "body{background:#202020;color:#ddd;font:13px sans-serif;margin:12px}\n"
    "#controls{display:flex;flex-wrap:wrap;gap:10px 24px;align-items:center;margin-bottom:10px}\n"
    ".caster{border:1px solid #555;padding:4px 8px;border-radius:4px}\n"
    "canvas{max-width:100%;image-rendering:pixelated;background:#000}\n"
    "output{display:inline-block;min-width:3em}\n"
    "pre{white-space:pre-wrap;color:#9c9;margin:6px 0}\n"
    "p.maths{color:#999;max-width:60em}\n";

/* The script: float32 maths like composite.c, the preview encoding like pngio.c. */
static const char page_script[] =
    "'use strict';\n"
    "// Float32 arithmetic as in composite.c: every operation rounded with fround.\n"
    "const f = Math.fround;\n"
    "const meta = JSON.parse(document.getElementById('meta').textContent);\n"
    "const W = meta.width, H = meta.height, N = W * H;\n"
    "const planes = (() => {\n"
    "  const text = document.getElementById('pixels').textContent;\n"
    "  const bin = atob(text.replace(/\\s+/g, ''));\n"
    "  const bytes = new Uint8Array(bin.length);\n"
    "  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);\n"
    "  const le = new Uint8Array(new Uint16Array([1]).buffer)[0] === 1;\n"
    "  const dv = new DataView(bytes.buffer);\n"
    "  const out = [];\n"
    "  for (let p = 0; p < bytes.length / (4 * N); p++) {\n"
    "    if (le) {\n"
    "      out.push(new Float32Array(bytes.buffer, p * N * 4, N));\n"
    "      continue;\n"
    "    }\n"
    "    const a = new Float32Array(N);\n"
    "    for (let i = 0; i < N; i++) a[i] = dv.getFloat32((p * N + i) * 4, true);\n"
    "    out.push(a);\n"
    "  }\n"
    "  return out;\n"
    "})();\n"
    "// planes: image R, G, B, then R, G, B of each caster in meta.casters order.\n"
    "const canvas = document.getElementById('view');\n"
    "const ctx = canvas.getContext('2d');\n"
    "const img = ctx.createImageData(W, H);\n"
    "const C0031308 = f(0.0031308), C1292 = f(12.92), C1055 = f(1.055), C0055 = f(0.055);\n"
    "const INV24 = f(1 / f(2.4));\n"
    "function rint(x) { // lrintf: to nearest, ties to even\n"
    "  const fl = Math.floor(x), d = x - fl;\n"
    "  if (d > 0.5) return fl + 1;\n"
    "  if (d < 0.5) return fl;\n"
    "  return fl % 2 === 0 ? fl : fl + 1;\n"
    "}\n"
    "function encode1(v) { // pngio_write_preview's srgb_encode8 after the exposure scale\n"
    "  if (!(v > 0)) return 0;\n"
    "  if (v >= 1) return 255;\n"
    "  const e = v <= C0031308 ? f(C1292 * v) : f(f(C1055 * f(Math.pow(v, INV24))) - C0055);\n"
    "  const q = rint(f(e * 255));\n"
    "  return q < 0 ? 0 : q > 255 ? 255 : q;\n"
    "}\n"
    "// encode1 rises with v, so each code q starts at one float, T[q]: found once\n"
    "// by bisection over the float bit patterns; a look-up then costs 8 compares.\n"
    "const T = (() => {\n"
    "  const bits = new Uint32Array(1), fl = new Float32Array(bits.buffer);\n"
    "  const t = new Float32Array(257);\n"
    "  bits[0] = 0x3f800000;\n"
    "  const oneBits = bits[0];\n"
    "  for (let q = 1; q <= 255; q++) {\n"
    "    let lo = 1, hi = oneBits; // encode1(float(hi)) = 255 >= q\n"
    "    while (lo < hi) {\n"
    "      const mid = lo + Math.floor((hi - lo) / 2);\n"
    "      bits[0] = mid;\n"
    "      if (encode1(fl[0]) >= q) hi = mid; else lo = mid + 1;\n"
    "    }\n"
    "    bits[0] = lo;\n"
    "    t[q] = fl[0];\n"
    "  }\n"
    "  t[0] = 0;\n"
    "  t[256] = Infinity;\n"
    "  return t;\n"
    "})();\n"
    "function encode(v, scale) {\n"
    "  if (!isFinite(v)) return 0;\n"
    "  v = f(v * scale);\n"
    "  if (!(v > 0)) return 0;\n"
    "  let lo = 0, hi = 255; // the largest q with T[q] <= v\n"
    "  while (lo < hi) {\n"
    "    const mid = (lo + hi + 1) >> 1;\n"
    "    if (T[mid] <= v) lo = mid; else hi = mid - 1;\n"
    "  }\n"
    "  return lo;\n"
    "}\n"
    "function hex2(v) { return v.toString(16).padStart(2, '0'); }\n"
    "function settings() {\n"
    "  const ev = f(parseFloat(document.getElementById('exposure').value));\n"
    "  const casters = meta.casters.map((name, i) => {\n"
    "    const on = document.getElementById('on-' + i).checked;\n"
    "    const kText = document.getElementById('strength-' + i).value;\n"
    "    const tintText = document.getElementById('tint-' + i).value;\n"
    "    const code = [1, 3, 5].map(j => parseInt(tintText.substr(j, 2), 16));\n"
    "    const k = on ? f(parseFloat(kText)) : 0;\n"
    "    return { name, on, kText, k, code, tint: code.map(c => f(c / 255)) };\n"
    "  });\n"
    "  return { ev, casters };\n"
    "}\n"
    "function command(s) {\n"
    "  let cmd = 'shadowlayers composite ' + meta.file + ' -o out.png';\n"
    "  if (s.ev !== 0) cmd += ' --exposure ' + document.getElementById('exposure').value;\n"
    "  for (const c of s.casters) {\n"
    "    if (!c.on) cmd += ' --strength ' + c.name + '=0';\n"
    "    else if (c.k !== 1) cmd += ' --strength ' + c.name + '=' + c.kText;\n"
    "    if (c.code.some(v => v !== 255))\n"
    "      cmd += ' --tint ' + c.name + '=#' + c.code.map(hex2).join('');\n"
    "  }\n"
    "  return cmd;\n"
    "}\n"
    "let renders = 0;\n"
    "function render() {\n"
    "  const s = settings();\n"
    "  const scale = f(Math.pow(2, s.ev));\n"
    "  const d = img.data;\n"
    "  // O = I + (D_1 + D_2 + ...), D = P - (k t) P, casters in the file's order.\n"
    "  const kt = s.casters.map(c => c.tint.map(t => f(c.k * t)));\n"
    "  for (let ch = 0; ch < 3; ch++) {\n"
    "    const I = planes[ch], nc = kt.length;\n"
    "    const S = kt.map((_, c) => planes[3 + 3 * c + ch]), K = kt.map(k => k[ch]);\n"
    "    for (let p = 0; p < N; p++) {\n"
    "      let acc = 0;\n"
    "      for (let c = 0; c < nc; c++) {\n"
    "        const P = S[c][p];\n"
    "        acc = f(acc + f(P - f(K[c] * P)));\n"
    "      }\n"
    "      d[p * 4 + ch] = encode(f(I[p] + acc), scale);\n"
    "    }\n"
    "  }\n"
    "  for (let p = 0; p < N; p++) d[p * 4 + 3] = 255;\n"
    "  ctx.putImageData(img, 0, 0);\n"
    "  const evText = document.getElementById('exposure').value;\n"
    "  document.getElementById('exposure-value').textContent = evText;\n"
    "  s.casters.forEach((c, i) => {\n"
    "    document.getElementById('strength-' + i + '-value').textContent = c.kText;\n"
    "  });\n"
    "  document.getElementById('command').textContent = command(s);\n"
    "  document.body.dataset.renders = String(++renders);\n"
    "}\n"
    "// Checkboxes fire 'input' too; 'change' covers older engines.\n"
    "for (const el of document.querySelectorAll('input')) {\n"
    "  el.addEventListener('input', render);\n"
    "  if (el.type === 'checkbox') el.addEventListener('change', render);\n"
    "}\n"
    "document.getElementById('reset').addEventListener('click', () => {\n"
    "  document.getElementById('exposure').value = '0';\n"
    "  meta.casters.forEach((c, i) => {\n"
    "    document.getElementById('on-' + i).checked = true;\n"
    "    document.getElementById('strength-' + i).value = '1';\n"
    "    document.getElementById('tint-' + i).value = '#ffffff';\n"
    "  });\n"
    "  render();\n"
    "});\n"
    "window.shadowlayersView = { render, settings, meta };\n"
    "render();\n";

/* Little-endian float32 planes in base64, 96 characters a line. */
typedef struct b64 {
    FILE *f;
    unsigned char buf[3];
    int nbuf, col;
} b64;

static void b64_flush3(b64 *b)
{
    static const char digits[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    unsigned v = (unsigned)b->buf[0] << 16 | (unsigned)b->buf[1] << 8 | b->buf[2];
    char out[4] = {digits[v >> 18 & 63], digits[v >> 12 & 63], digits[v >> 6 & 63], digits[v & 63]};
    if (b->nbuf < 3)
        out[3] = '=';
    if (b->nbuf < 2)
        out[2] = '=';
    fwrite(out, 1, 4, b->f);
    b->col += 4;
    if (b->col >= 96) {
        fputc('\n', b->f);
        b->col = 0;
    }
    b->nbuf = 0;
    memset(b->buf, 0, 3);
}

static void b64_plane(b64 *b, const float *v, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        uint32_t u;
        memcpy(&u, &v[i], 4);
        for (int k = 0; k < 4; k++) {
            b->buf[b->nbuf++] = (unsigned char)(u >> (8 * k));
            if (b->nbuf == 3)
                b64_flush3(b);
        }
    }
}

/* Frames larger than this many pixels are embedded box-averaged by an
 * integer factor, so that a production frame's page stays a page. */
#define VIEW_MAX_PIXELS (1920 * 1080)
static int64_t view_max_pixels = VIEW_MAX_PIXELS;

void view_set_max_pixels(int64_t pixels)
{
    view_max_pixels = pixels > 0 ? pixels : VIEW_MAX_PIXELS;
}

/* The smallest factor that brings width x height within the limit. */
static int view_factor(int width, int height)
{
    int k = 1;
    while ((int64_t)((width + k - 1) / k) * ((height + k - 1) / k) > view_max_pixels)
        k++;
    return k;
}

/* Plane v (width x height) averaged over k x k boxes (fewer at the right and
 * bottom edges), then embedded. */
static void b64_plane_scaled(b64 *b, const float *v, int width, int height, int k, float *row)
{
    if (k == 1) {
        b64_plane(b, v, (size_t)width * (size_t)height);
        return;
    }
    int w2 = (width + k - 1) / k;
    for (int y2 = 0; y2 < height; y2 += k) {
        int y1 = y2 + k < height ? y2 + k : height;
        for (int x = 0; x < w2; x++) {
            int x0 = x * k, x1 = x0 + k < width ? x0 + k : width;
            double sum = 0;
            for (int y = y2; y < y1; y++)
                for (int xx = x0; xx < x1; xx++)
                    sum += (double)v[(size_t)y * (size_t)width + (size_t)xx];
            row[x] = (float)(sum / ((double)(y1 - y2) * (double)(x1 - x0)));
        }
        b64_plane(b, row, (size_t)w2);
    }
}

/* Text for HTML element content and attribute values. */
static void html_text(FILE *f, const char *s)
{
    for (; *s; s++) {
        switch (*s) {
        case '<':
            fputs("&lt;", f);
            break;
        case '>':
            fputs("&gt;", f);
            break;
        case '&':
            fputs("&amp;", f);
            break;
        case '"':
            fputs("&quot;", f);
            break;
        default:
            fputc(*s, f);
        }
    }
}

static const char *base_name(const char *path)
{
    const char *slash = strrchr(path, '/');
    return slash ? slash + 1 : path;
}

static void write_page(FILE *f, const composite_source *src, const char *in_path,
                       const int *casters, int ncasters, float *row)
{
    fputs("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>", f);
    html_text(f, base_name(in_path));
    fputs(" - shadowlayers view</title>\n<style>\n", f);
    fputs(page_style, f);
    fputs("</style>\n</head>\n<body>\n<div id=\"controls\">\n", f);
    fputs("<label>exposure <input type=\"range\" id=\"exposure\" min=\"-8\" max=\"8\" "
          "step=\"0.1\" value=\"0\"> <output id=\"exposure-value\">0</output></label>\n",
          f);
    for (int i = 0; i < ncasters; i++) {
        const char *name = src->layers[casters[i]].name;
        fputs("<div class=\"caster\" data-caster=\"", f);
        html_text(f, name);
        fprintf(f, "\"><label><input type=\"checkbox\" id=\"on-%d\" checked> ", i);
        html_text(f, name);
        fprintf(f,
                "</label> <label>strength <input type=\"range\" id=\"strength-%d\" min=\"0\" "
                "max=\"3\" step=\"0.01\" value=\"1\"> <output id=\"strength-%d-value\">1</output>"
                "</label> <label>tint <input type=\"color\" id=\"tint-%d\" value=\"#ffffff\">"
                "</label></div>\n",
                i, i, i);
    }
    fputs("<button id=\"reset\">reset</button>\n</div>\n", f);
    int k = view_factor(src->width, src->height);
    int w2 = (src->width + k - 1) / k, h2 = (src->height + k - 1) / k;
    fprintf(f, "<canvas id=\"view\" width=\"%d\" height=\"%d\"></canvas>\n", w2, h2);
    if (k > 1)
        fprintf(f,
                "<p class=\"maths\" id=\"scaled\">Shown at 1/%d size: %dx%d, each pixel the mean "
                "of %dx%d of the file's %dx%d (the page would be too large at full size). The "
                "command writes the full size.</p>\n",
                k, w2, h2, k, k, src->width, src->height);
    fputs("<pre id=\"command\"></pre>\n<p class=\"maths\">Per channel, with I the image and S a "
          "caster's shadow layer: O = I + sum over casters of (S - k t S), k the strength (0 "
          "when switched off), t the tint (the picker's components / 255); then the preview: "
          "2^exposure, clamped to [0, 1], sRGB. The same as the command above.</p>\n",
          f);
    fputs("<script type=\"application/json\" id=\"meta\">{\"file\": ", f);
    json_string(f, base_name(in_path));
    fprintf(f, ", \"width\": %d, \"height\": %d, \"casters\": [", w2, h2);
    for (int i = 0; i < ncasters; i++) {
        fputs(i ? ", " : "", f);
        json_string(f, src->layers[casters[i]].name);
    }
    fputs("]}</script>\n<script type=\"application/octet-stream\" id=\"pixels\">\n", f);
    b64 b = {.f = f};
    for (int c = 0; c < 3; c++)
        b64_plane_scaled(&b, src->image[c], src->width, src->height, k, row);
    for (int i = 0; i < ncasters; i++)
        for (int c = 0; c < 3; c++)
            b64_plane_scaled(&b, src->layers[casters[i]].rgb[c], src->width, src->height, k, row);
    if (b.nbuf)
        b64_flush3(&b);
    fputs("\n</script>\n<script>\n", f);
    fputs(page_script, f);
    fputs("</script>\n</body>\n</html>\n", f);
}

sl_status view_write_page(const composite_source *src, const char *in_path, const char *out_path)
{
    /* Casters: the layers that are not sub-layers, in the file's order. */
    int *casters = malloc(((size_t)src->nlayers + 1) * sizeof *casters);
    float *row = malloc(((size_t)src->width + 1) * sizeof *row); /* one scaled row */
    if (!casters || !row) {
        free(casters);
        free(row);
        return error_msg("out of memory");
    }
    int nc = 0;
    for (int i = 0; i < src->nlayers; i++)
        if (src->layers[i].light < 0 && src->layers[i].part == LAYER_PART_ALL)
            casters[nc++] = i;
    char *tmp = fileio_temp_path(out_path);
    if (!tmp) {
        free(casters);
        free(row);
        return SL_ERROR;
    }
    FILE *f = fopen(tmp, "wb");
    sl_status st = SL_OK;
    if (!f) {
        st = error_msg("cannot write '%s': %s", out_path, strerror(errno));
    } else {
        write_page(f, src, in_path, casters, nc, row);
        bool bad = ferror(f) != 0;
        if (fclose(f) != 0 || bad) {
            st = error_msg("cannot write '%s': %s", out_path, strerror(errno));
            fileio_discard(tmp);
        } else {
            st = fileio_commit(tmp, out_path);
        }
    }
    free(tmp);
    free(casters);
    free(row);
    return st;
}
