#pragma once
// The render service's page for the person watching the robot (GET /): one self-contained
// HTML file (no CDN, no build step) that polls GET /status and /path, draws a top view of the
// cameras and keyframes, and shows a render from a pose the user steers (drag to look or
// orbit, WASD/QE to fly, wheel to move; pinhole or ERP), re-rendered when the map's revision
// changes. window.odgsViewer exposes its state (pose, revision, renders) to scripts.
namespace odgs::runtime {

const char* viewer_page_html();

}  // namespace odgs::runtime
