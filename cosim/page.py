"""Self-contained HTML result pages that check themselves when a browser opens them.

:data:`LOAD_CHECK` is an inline script for the page's ``<head>``: it records script errors,
``console.error`` calls and resources that fail to load, and on ``load`` writes them, with
every image that did not decode, into the attributes of ``<div id="page-check" hidden>``
(``data-loaded``, ``data-errors``, ``data-error-text``, ``data-images``,
``data-broken-images``). A headless browser's dumped DOM then tells a test whether the page
rendered as a person would see it.
"""

from __future__ import annotations

LOAD_CHECK = """<script>
window.pageErrors = [];
window.addEventListener("error", function (e) {
  var what = e.target && e.target !== window && e.target.src ? "failed to load " + e.target.src : (e.message || e.type);
  window.pageErrors.push(String(what));
}, true);
(function () {
  var original = console.error;
  console.error = function () { window.pageErrors.push(Array.prototype.join.call(arguments, " ")); original.apply(console, arguments); };
})();
window.addEventListener("load", function () {
  var broken = [];
  for (var img of document.images) { if (!img.complete || img.naturalWidth === 0) broken.push(img.getAttribute("src")); }
  var check = document.getElementById("page-check");
  check.setAttribute("data-errors", String(window.pageErrors.length));
  check.setAttribute("data-error-text", window.pageErrors.join(" | "));
  check.setAttribute("data-images", String(document.images.length));
  check.setAttribute("data-broken-images", broken.join(" "));
  check.setAttribute("data-loaded", "1");
});
</script>"""

#: The element :data:`LOAD_CHECK` writes into; put it at the end of ``<body>``.
CHECK_ELEMENT = '<div id="page-check" hidden></div>'

STYLE = """<style>body{font-family:sans-serif;max-width:1100px;margin:auto} td,th{padding:2px 10px;text-align:left}
tr:nth-child(even){background:#f3f3f3} img{max-width:100%} .outcome{font-size:1.4em}</style>"""
