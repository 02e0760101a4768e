// Upload of a volume file from the user's computer: POST /api/v1/volumes?name=... with the file
// as the body, with progress (XMLHttpRequest: fetch cannot report upload progress).
// Depends on: api.js (ApiError).
import { ApiError } from './api.js';

// Sends `file` (a File or Blob with a name); onProgress(fraction) while it travels. Resolves to
// the new volume's listing entry; rejects with an ApiError (field "file" or "name" for what the
// server could not read or store).
export function uploadVolume(file, { onProgress = () => {}, signal } = {}) {
  return new Promise((resolve, reject) => {
    const xhr = new XMLHttpRequest();
    xhr.open('POST', `/api/v1/volumes?name=${encodeURIComponent(file.name)}`);
    xhr.setRequestHeader('Content-Type', 'application/octet-stream');
    xhr.responseType = 'json';
    xhr.upload.onprogress = (e) => e.lengthComputable && onProgress(e.loaded / e.total);
    xhr.onload = () => {
      const body = xhr.response;
      if (xhr.status === 201 && body) return resolve(body);
      const e = body && body.error;
      if (xhr.status === 401) window.dispatchEvent(new CustomEvent('ivie:unauthorized', { detail: e || {} }));
      reject(e ? new ApiError(xhr.status, e.code || '', e.message || '', e.field || 'file')
        : new ApiError(xhr.status, `http_${xhr.status}`, `the server answered ${xhr.status}`, 'file'));
    };
    xhr.onerror = () => reject(new ApiError(0, 'network', 'the upload was cut off: the server cannot be reached', 'file'));
    xhr.onabort = () => reject(new DOMException('cancelled', 'AbortError'));
    signal?.addEventListener('abort', () => xhr.abort());
    xhr.send(file);
  });
}
