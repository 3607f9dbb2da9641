// The four views (Live, Map, Camera, Library) as tabs: showing one refreshes
// what it draws.

import {$} from './state.js';
import {refreshPanorama} from './camera.js';
import {redraw, refreshTree} from './map.js';
import {refreshLibrary} from './library.js';

export const TABS = ['live', 'map', 'camera', 'library'];
export function showTab(name) {
  for (const t of TABS) {
    const selected = t === name;
    $(`tab-${t}`).setAttribute('aria-selected', String(selected));
    $(`tab-${t}`).tabIndex = selected ? 0 : -1;
    $(`view-${t}`).hidden = !selected;
  }
  if (name === 'map') refreshTree();
  if (name === 'library') refreshLibrary();
  if (name === 'camera') refreshPanorama();
  redraw();
}
