// scara_lab book: opened from a folder (file://), a browser refuses the requests Sphinx's search
// makes for the summaries under its results; there the results are shown without them.
if (window.location.protocol === "file:" && typeof DOCUMENTATION_OPTIONS !== "undefined") {
  DOCUMENTATION_OPTIONS.SHOW_SEARCH_SUMMARY = false;
}
