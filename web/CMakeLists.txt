# The 3D view's page (`kaboum view`): web/page and the parts of three.js it imports, from
# web/node_modules (npm ci from web/package-lock.json, run by deploy/setup.sh), installed to
# P/share/kaboum/web with the same layout, so the installed kaboum finds and serves it.
set(KABOUM_WEB_DEST ${CMAKE_INSTALL_DATADIR}/kaboum/web)
install(DIRECTORY page DESTINATION ${KABOUM_WEB_DEST})
set(three ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/three)
if(EXISTS ${three}/build/three.module.min.js)
  install(FILES ${three}/build/three.module.min.js DESTINATION ${KABOUM_WEB_DEST}/node_modules/three/build)
  install(FILES ${three}/LICENSE ${three}/package.json DESTINATION ${KABOUM_WEB_DEST}/node_modules/three)
  foreach(module controls/OrbitControls geometries/ConvexGeometry math/ConvexHull renderers/CSS2DRenderer
                 loaders/GLTFLoader utils/BufferGeometryUtils)
    get_filename_component(folder ${module} DIRECTORY)
    install(FILES ${three}/examples/jsm/${module}.js
            DESTINATION ${KABOUM_WEB_DEST}/node_modules/three/examples/jsm/${folder})
  endforeach()
else()
  message(WARNING "web/node_modules/three is missing (run deploy/setup.sh): `kaboum view` "
                  "will refuse to start until three.js is installed")
endif()
