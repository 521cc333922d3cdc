// The API reference page: Swagger UI on the document the server serves next to this page
// (../api/v1/openapi.json, relative so that the page works under any prefix).
window.ui = window.SwaggerUIBundle({
  url: new URL('../api/v1/openapi.json', window.location.href).href,
  dom_id: '#swagger-ui',
  deepLinking: true,
  docExpansion: 'list',
  tryItOutEnabled: false,
});
