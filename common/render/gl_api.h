// Internal to pw::render: the OpenGL API, linked directly from libOpenGL (GLVND dispatches to
// the current context's driver, EGL or GLX alike).
#pragma once

#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/gl.h>
#include <GL/glext.h>
