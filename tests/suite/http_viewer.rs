//! `GET /viewer`: the page and its files from the binary, and the examples it offers (the page
//! itself is tested in a browser by `tests/viewer/`).

use crate::helpers::*;

#[tokio::test]
async fn the_viewer_and_its_files_are_served_from_the_binary() {
    let app = spawn().await;
    for (path, media_type, needle) in [
        ("/viewer", "text/html", "/viewer/viewer.js"),
        ("/viewer/", "text/html", "/viewer/viewer.css"),
        ("/viewer/viewer.js", "text/javascript", "/v1/plan"),
        ("/viewer/viewer.css", "text/css", "#layers"),
    ] {
        let r = app.get(path).await;
        assert_eq!(r.status(), 200, "{path}");
        let h = r.headers();
        assert!(
            h["content-type"].to_str().unwrap().starts_with(media_type),
            "{path}"
        );
        assert_eq!(h["cache-control"], "no-cache", "{path}");
        assert!(h["content-security-policy"]
            .to_str()
            .unwrap()
            .contains("default-src 'self'"));
        let body = r.text().await.unwrap();
        assert!(body.contains(needle), "{path} lacks {needle}");
        // offline: no address elsewhere (the SVG namespace is a name, never fetched)
        let addresses = body.replace("http://www.w3.org/2000/svg", "");
        assert!(
            !addresses.contains("http://") && !addresses.contains("https://"),
            "{path}"
        );
    }
}

#[tokio::test]
async fn the_viewer_offers_the_examples_and_refuses_other_names() {
    let app = spawn().await;
    for name in [
        "map-room-20-pillars",
        "map-corridor",
        "map-warehouse",
        "map-grid-corridor",
        "figure-eight",
        "two-cells",
        "worked-example-1",
    ] {
        let r = app.get(&format!("/viewer/examples/{name}.json")).await;
        assert_eq!(r.status(), 200, "{name}");
        let served: serde_json::Value = r.json().await.unwrap();
        assert_eq!(served, example(&format!("{name}.json")), "{name}");
    }
    let r = app.get("/viewer/examples/..%2FCargo.toml").await;
    assert_eq!(r.status(), 404);
    assert_eq!(r.headers()["content-type"], "application/problem+json");
    assert_eq!(app.get("/viewer/nothing.js").await.status(), 404);
}
