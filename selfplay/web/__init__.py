"""`selfplay serve`: the board in the browser (docs/web.md): sessions, the arena browser, the app and its page."""
